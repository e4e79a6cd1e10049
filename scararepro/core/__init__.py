"""The pure core: the arm, references, saturations, controllers and their observers, the two
closed loops (reference and compiled) and the metrics. No file I/O.
"""
