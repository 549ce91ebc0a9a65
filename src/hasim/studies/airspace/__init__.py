"""The crowded airspace of paper II and IV-B (Fig. 1; DESIGN 8.3).

* :mod:`~hasim.studies.airspace.levels`: the responsibility modes (manned, shared,
  uas) and the pilot level mix (10/60/30 % of levels 0/1/2);
* :mod:`~hasim.studies.airspace.run`: one run, a pure function of (config, seed):
  synthetic traffic, levels and engine seed drawn from the seed; the ``"airspace"``
  run kind of the study runner;
* :mod:`~hasim.studies.airspace.rundir`: one run written as a directory (``hasim
  airspace``), with the plan view of Fig. 1.
"""
