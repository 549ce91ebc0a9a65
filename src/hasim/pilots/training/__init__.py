"""How the level-k pilots are learned (paper III-A/III-B; DESIGN 6): training only.

* :mod:`~hasim.pilots.training.reward`: the reward of paper eq 11;
* :mod:`~hasim.pilots.training.nfq`, :mod:`~hasim.pilots.training.fqi`,
  :mod:`~hasim.pilots.training.rprop`: Neural Fitted Q Iteration (Riedmiller 2005) with
  full-batch iRprop+ on distinct patterns;
* :mod:`~hasim.pilots.training.env`: the training environment (the engine, a recording
  explorer, encounter batches);
* :mod:`~hasim.pilots.training.trainer`: level k among frozen level-(k-1) pilots;
* :mod:`~hasim.pilots.training.evaluate`, :mod:`~hasim.pilots.training.jobs`: the LoS
  evaluation table and the jobs behind ``hasim train``.

What a pilot is at run time (observation, actions, level-k policies, dynamic level-k,
policy files) is :mod:`hasim.pilots`, which never imports this package. Training sits
above the engine and the scenarios (it simulates encounters), below the studies.
"""
