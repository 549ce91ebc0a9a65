"""Who is responsible for separation (paper IV-B, Figs. 18-21; DESIGN 9.3).

* :mod:`~hasim.studies.responsibility.study`: {manned, shared, uas} x resolvers x seeds
  through the study runner (resumable);
* :mod:`~hasim.studies.responsibility.claims`: the paper's four claims and how a claim
  is judged (marginal and paired 95% intervals);
* :mod:`~hasim.studies.responsibility.report`: figures, ``summary.json``, the claims
  table, the section of ``docs/results.md``.
"""
