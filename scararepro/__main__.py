from scararepro.cli import main

main()
