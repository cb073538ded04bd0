"""Rule plot_flight_profiles: Blom 2021 Fig 4, the nominal flight profile of each UA type."""

from uastpr.figures import flight_profiles
from uastpr.io import script_logging

log = script_logging(snakemake)  # noqa: F821
p = snakemake.params  # noqa: F821
flight_profiles(p.ua_types, p.profile, snakemake.output[0], label=p.label)  # noqa: F821
