"""The studies: one module per question the pipeline answers beyond the default indicators.

The comparison with the papers' tables (:mod:`.compare`), He's experiments and the experiment
files (:mod:`.experiment`), the convergence study (:mod:`.convergence`), the mitigations
(:mod:`.mitigations`), SORA's ground-risk class and volumes (:mod:`.sora`) and risk by time of
day (:mod:`.time_of_day`).  Each takes plain values and arrays from the stages and uses the
layers below.
"""
