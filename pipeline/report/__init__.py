"""The report: Table 1 and its layers, the comparison, labels.csv, the numerics note, the figures
(``figures/``), the audit's files, index.html and the manifest.

May import: ``pipeline.execute`` (the audit that ``report.audit`` asks for) and below.
"""
