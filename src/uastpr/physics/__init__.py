"""The physics: plain arrays in, plain arrays out.

The descent after a failure (:mod:`.descent`: ballistic, Blom's and He's equations of motion;
:mod:`.descent_modes`: parachute, glide and the mode mixes), the fatality model
(:mod:`.fatality`), the counter-based random numbers every draw comes from (:mod:`.rng`),
the nominal flight profiles of a delivery (:mod:`.profile`) and the analysis grid's geometry
and coordinate systems (:mod:`.grid`).  Nothing here reads a config, a file or Snakemake; every
other layer builds on it.
"""
