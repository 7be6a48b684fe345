"""Does the posture filter hold on motion it was not tuned on? Three sources, one default.

``python -m experiments.estimation_generalisation [--quick] [--stage tune|held-out|all]``
writes ``results/estimation_generalisation/``.

Sources (``sources``), each with a tuning set and a held-out set:

1. today's synthetic generator (``estimation_study.synthetic_motion``: hand paths planned,
   resolved-rate IK toward a drifting preferred posture);
2. real human motion with exact truth: the UE_ADL reference postures of the real-data study,
   replayed by forward kinematics on bodies of 1.55, 1.70 and 1.85 m (``replay``);
3. a generator of another structure: postures planned in joint space, minimum-jerk between via
   postures drawn whole around a habit (``reaches``).

Candidates (``candidates``): the filter a user gets from ``python -m estimation`` today, and
the same filter with its rest posture, and its spring, learned from the UE_ADL development
participant ADL001 alone (``rest_model``: the median posture; the spring whose stationary
spread is ADL001's, or a quarter of it). The tuning stage runs every candidate on the tuning
sets (ADL001's trials each scored with the model learned from the other seven) and fixes the
default by ``run.CHOICE_RULE``, dated, in chosen.json; the held-out stage runs today's default
and the chosen one, once, on the held-out sets (synthetic seed 0, ADL002 and ADL003, reach
seed 0).
"""
