"""The report: tables, figures, claims and their verdicts, the paper's numbers, HTML/PDF and
its check.
"""
