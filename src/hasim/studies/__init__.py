"""The paper's studies (paper IV; DESIGN 9), one package per part of the paper.

* :mod:`hasim.studies.encounters`: IV-A, Fig. 5, random single encounters (5000 per
  horizon and pairing) with the difficult-to-resolve oracle;
* :mod:`hasim.studies.scripted`: IV-A, Figs. 6-17, the two scripted encounters in
  the paper's four cases and with the literal dynamic pilot;
* :mod:`hasim.studies.airspace`: II and IV-B, Fig. 1, the crowded airspace (188 manned
  aircraft + 3 UAS), the responsibility modes and the pilot level mix;
* :mod:`hasim.studies.responsibility`: IV-B, Figs. 18-21, who resolves, and the
  paper's four claims judged on our numbers;
* :mod:`hasim.studies.paper`: all of the above into one ``report.html`` (``hasim
  paper``); :mod:`hasim.studies.results_doc` writes each study's section of
  ``docs/results.md``.

Imports: a study may use everything below it (the runner, viz, training, scenarios,
sim, pilots, ...); nothing below imports a study, and the CLI is the only layer above
(``tests/test_architecture.py``).
"""
