"""The risk estimate: the Monte Carlo crash kernel and what is computed from its runs.

The kernel that simulates failures and descents flight by flight (:mod:`.simulate`), the
estimator core that scores every simulation's runs, the Blom kernel's flights and the path
simulations (:mod:`.estimator`), the chunk and run stores (:mod:`.store`), the reuse of stored
runs for variants that do not change a descent (:mod:`.reuse`), the indicators (IR, CGR, FN:
:mod:`.indicators`), the Monte Carlo intervals of the IR-grid ones (:mod:`.intervals`) and the
risk along a route (:mod:`.route_profile`).  Uses the physics and inputs layers.
"""
