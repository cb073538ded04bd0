"""The config keys each rule's job reads: its ``cfg`` param is the config cut to them
(:func:`uastpr.config.config_subset`), so a change of any other key reruns none of its jobs.

Their own module, without imports, so that the workflow's rule files read them without
importing the stages (and the libraries they load) when Snakemake parses the workflow.
"""

#: A Blom chunk job (``simulate_blom_chunk``).
BLOM_SIM_KEYS = ("seed", "scenario.hub_xy", "model", "profile", "ua_types", "wind.shear_exponent",
                 "simulation.chunk_size_flights", "simulation.fn_max", "simulation.estimator")
#: A He simulation (not the sweep lists of Experiments II and III).
HE_SIM_KEYS = ("seed", "model", "profile", "ua_types", "wind.shear_exponent", "wind.measurement_height_m",
               "wind.cutoff_speed_ms", "simulation.he_runs_per_second", "simulation.fn_max",
               "simulation.path_estimator", "simulation.track_piece_m", "demand.he.ua_type", "demand.he.payload_kg")
#: A reduction of stores to indicators.
REDUCE_KEYS = ("seed", "scenario.hub_xy", "scenario.crs", "operation.hubs", "ua_types", "model.nav_sigma_h_m")
#: The route export (the profile's heights, the UA types' speeds).
ROUTE_KEYS = ("profile", "ua_types", "demand.he.ua_type", "intents", "sora.flight_geography_half_width_m")
#: The operation's jobs.
OPERATION_KEYS = ("seed", "scenario", "model", "profile", "ua_types", "wind.shear_exponent",
                  "wind.measurement_height_m", "wind.cutoff_speed_ms", "simulation.he_runs_per_second",
                  "simulation.fn_max", "simulation.path_estimator", "simulation.track_piece_m", "operation")
#: The route profiles (``profile_he_routes``).
PROFILE_KEYS = ("seed", "model", "profile", "ua_types", "demand.he.ua_type", "demand.he.payload_kg")
#: The SORA assessment.
SORA_KEYS = ("seed", "sora", "model", "profile", "ua_types", "wind.shear_exponent", "wind.measurement_height_m",
             "wind.cutoff_speed_ms", "simulation.fn_max", "demand.he.ua_type", "demand.he.payload_kg",
             "scenario.hub_xy", "scenario.service_radius_m")
#: The population of the time-of-day periods.
POPULATION_KEYS = ("time_of_day", "demand.hourly_profile", "census.landcover_path", "scenario.crs")
