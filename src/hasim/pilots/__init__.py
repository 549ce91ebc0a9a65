"""Manned-aircraft pilots at run time (paper III; DESIGN 6).

The pilot Protocol (:mod:`~hasim.pilots.base`), the five actions, the observation
(paper III-B) and its reference path, level-0, the level-k policies of the shipped
networks (:mod:`~hasim.pilots.levelk`, :mod:`~hasim.pilots.policy_store`), dynamic
level-k (:mod:`~hasim.pilots.dynamic`) and the registry of pilots by name. Learning
them is :mod:`hasim.pilots.training`. Imports: geometry, dynamics and the foundation
only (never the engine, the scenarios or training).
"""
