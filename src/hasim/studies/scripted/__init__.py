"""The two scripted encounters of paper IV-A (Figs. 6-17; DESIGN 8.2, 9.2).

:mod:`~hasim.studies.scripted.study` flies them in the paper's four cases (L1 vs L0,
L2 vs L1, L1 vs L1, dynamic vs L1) and with the literal dynamic pilot (D1litvL1) into
run directories ``hasim replay`` reads, and draws the
trajectory and distance figures; :mod:`~hasim.studies.scripted.docs` writes the
section of ``docs/results.md``.
"""
