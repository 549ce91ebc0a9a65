"""Single encounters (paper IV-A, Fig. 5; DESIGN 8.1, 9.1).

* :mod:`~hasim.studies.encounters.study`: the study, every (horizon, pairing) as one
  batched simulation of the same random encounters;
* :mod:`~hasim.studies.encounters.difficult` and :mod:`~hasim.studies.encounters.search`:
  the exact "difficult to resolve" oracle (docs/difficult.md);
* :mod:`~hasim.studies.encounters.summary`: ``summary.json``, ``encounters.parquet``,
  ``fig5.png``;
* :mod:`~hasim.studies.encounters.docs`: the section of ``docs/results.md``, beside the
  paper's numbers.
"""
