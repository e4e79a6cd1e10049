from scararepro.cli.app import main

main()
