"""The planning: where and how often the flights go.

The demand (Blom's sampled deliveries, He's destinations: :mod:`.demand`), the risk-aware paths
of He eq. 7 and their files (:mod:`.plan`, :mod:`.paths_io`), and the volume-aware planner of
the operator's routes (:mod:`.volume_plan`).  Uses the layers below (the volume-aware planner
scores its candidates with the estimator core).
"""
