"""``hasim paper``: every study of the paper from the shipped policies, into one report.

:mod:`~hasim.studies.paper.run` runs the stages (encounters, scripted, airspace,
responsibility, replays) and writes ``paper.json``; :mod:`~hasim.studies.paper.report`
composes ``report.html`` from the studies' own outputs (docs/paper.md).
"""
