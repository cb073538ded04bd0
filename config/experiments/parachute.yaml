# A parachute sweep (README, "Mitigations"): He's plan of demand.he.volume_sweep_ratio with a
# parachute on every UA, its deployment failure probability from 0 to 0.2 and its deployment
# delay 0.5 s (the study's), 1.5 s or 3 s (ASTM F3322 tests deployments after 3 s of free fall).  Each combination is one variant, in
# results/<scenario>/parachute/<variant>/; every variant simulates the descents again.
#   snakemake --cores 2 experiment --configfile config/experiments/parachute.yaml
# The UA types are the default ones (Blom Table 1) with the parachute of the mitigations study
# (config/config.yaml, docs/model.md §4.4).
ua_types:
  - {name: small, mass_kg: 2.7, payload_max_kg: 1.0, range_km: 15, cruise_speed_ms: 12, ascent_speed_ms: 7.5,
     descent_speed_ms: 6, frontal_area_m2: 0.1, planform_area_m2: 1.1, characteristic_dimension_m: 1.48,
     max_speed_ms: 15, descent_modes: {parachute: 1.0},
     parachute: {canopy_cd_area_m2: 2.37, deploy_delay_s: 0.5, inflation_s: 1.0, failure_probability: 0.05,
                 min_height_m: 20}}
  - {name: large, mass_kg: 6.0, payload_max_kg: 3.0, range_km: 25, cruise_speed_ms: 20, ascent_speed_ms: 10,
     descent_speed_ms: 8, frontal_area_m2: 0.4, planform_area_m2: 3.9, characteristic_dimension_m: 2.79,
     max_speed_ms: 20, descent_modes: {parachute: 1.0},
     parachute: {canopy_cd_area_m2: 5.77, deploy_delay_s: 0.5, inflation_s: 1.5, failure_probability: 0.05,
                 min_height_m: 30}}
experiment:
  name: parachute
  description: a parachute on every UA, deployment failure probability 0-0.2, deployment delay 0.5-3 s
  vary:
    ua_types.*.parachute.failure_probability: [0.0, 0.05, 0.1, 0.2]
    ua_types.*.parachute.deploy_delay_s: [0.5, 1.5, 3.0]
