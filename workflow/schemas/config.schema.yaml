$schema: "https://json-schema.org/draft/2020-12/schema"
title: uastpr configuration
description: >-
  One scenario (a city's census, wind record, hub and grid), the third-party-risk model
  parameters (Blom 2021, He 2022), and a seed.  Every key has a description and a default; an
  unknown key, a wrong type or an out-of-range value stops the workflow before any job.
type: object
additionalProperties: false
properties:
  seed:
    description: Master seed (non-negative integer). Every random number (synthetic inputs, demand, crash runs) is a function of it.
    type: integer
    minimum: 0
    default: 20210526
  scenario:
    description: Where and on which grid.
    type: object
    additionalProperties: false
    default: {}
    properties:
      name:
        description: Scenario name; outputs go to results/<name>/. Letters, digits, '-' and '_'.
        type: string
        pattern: "^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$"
        default: synthetic-delft
      label:
        description: Label shown in every figure and table title (e.g. 'synthetic' or 'real CBS 2017 / KNMI 344').
        type: string
        minLength: 1
        default: synthetic
      crs:
        description: "Analysis CRS: any projected CRS whose axes are in metres, as pyproj reads it (e.g. 'EPSG:28992' RD New, 'EPSG:32631' UTM 31N, or WKT); a geographic CRS (degrees) or one in feet is refused. scenario.hub_xy and scenario.extent are in it, every census file and raster in another CRS is reprojected into it, and every GeoTIFF, GeoPackage and Zarr output carries it. Wind directions (from true north) are rotated into the grid by the CRS's meridian convergence at the hub."
        type: string
        minLength: 1
        default: "EPSG:28992"
      hub_xy:
        description: "Hub coordinates [x, y] in metres of scenario.crs (the default is in EPSG:28992, RD New). null when the hub is given as scenario.hub_lonlat (a config merged over config/config.yaml must set it to null then)."
        type: [array, "null"]
        items: {type: number}
        minItems: 2
        maxItems: 2
        default: [84500, 446500]
      hub_lonlat:
        description: "Hub as [longitude, latitude] in degrees (WGS 84), instead of scenario.hub_xy: it is transformed to scenario.crs, which gives hub_xy. Give one of the two (both only when they are the same point to 0.01 m). null: the hub is scenario.hub_xy. With hub_lonlat and no extent in the config, the extent is derived (scenario.extent null)."
        type: [array, "null"]
        items: {type: number}
        minItems: 2
        maxItems: 2
        default: null
      service_radius_m:
        description: Blom service radius around the hub (m); destinations and resident counts are taken inside it.
        type: number
        exclusiveMinimum: 0
        default: 2500
      extent:
        description: "Analysis extent [xmin, ymin, xmax, ymax] in metres of scenario.crs (the default is in EPSG:28992), each a multiple of cell_size_m. Crash runs outside it meet no population. null derives it: the square centred on the hub of half side max(scenario.service_radius_m, demand.he.service_radius_m, scenario.square_side_m / 2) + scenario.extent_margin_m, snapped outward to multiples of cell_size_m, plan.cell_m and (census.source synthetic) census.synthetic.grid_cell_m."
        type: [array, "null"]
        items: {type: number}
        minItems: 4
        maxItems: 4
        default: [81000, 443000, 88000, 450000]
      extent_margin_m:
        description: "Margin (m) beyond the largest service radius or half square of a derived extent (scenario.extent null); crash runs beyond the extent meet no population, and Blom's descents land within a few hundred metres of the track. Not used when scenario.extent is given."
        type: number
        minimum: 0
        default: 1200
      cell_size_m:
        description: Side of a square analysis-grid cell (m); Blom uses 5 m (|G| = 25 m²). The largest grid-sized job must fit this machine's memory (or the UASTPR_MEM_LIMIT_MB environment variable, in MB); a grid that does not is refused before any job, naming its cells and the GiB it needs.
        type: number
        exclusiveMinimum: 0
        default: 5
      square_side_m:
        description: Side of the He analysis square centred on the hub (m); its residents are reported (He ~130,000 in 6.6 km × 6.6 km).
        type: number
        exclusiveMinimum: 0
        default: 6600
  census:
    description: Population input, rasterised onto the analysis grid conserving every area's total.
    type: object
    additionalProperties: false
    default: {}
    properties:
      source:
        description: "'synthetic' (a Delft-like city generated from the seed), 'cbs_grid' (CBS vierkant squares), 'cbs_polygons' (CBS wijk/buurt polygons, or any file of areas and/or points), 'uniform' (a constant density), 'raster' (a single-band GeoTIFF of persons per cell or per km² in any CRS, cell size and origin, e.g. WorldPop, regridded by exact area weights) or 'dasymetric' (census areas, as for cbs_polygons, whose residents go to their cells in proportion to land-cover weight × area, census.landcover_path). The file of cbs_grid / cbs_polygons / dasymetric may hold points (e.g. address counts) beside or instead of areas: a point's persons go to the cell holding it, a MultiPoint's are shared equally by its points. Other geometries (lines, collections) are refused."
        type: string
        enum: [synthetic, cbs_grid, cbs_polygons, uniform, raster, dasymetric]
        default: synthetic
      path:
        description: Census file for cbs_grid / cbs_polygons / dasymetric (GeoPackage, GeoJSON or any OGR vector format, with areas (Polygon, MultiPolygon) and/or points (Point, MultiPoint) and at least one feature) or for raster (a single-band raster GDAL reads, with a CRS; nodata and NaN are 0 persons); relative paths are relative to the repository root. Rasterisation fails when the persons on the grid differ from those of the features inside it by more than 1e-9 (relative).
        type: [string, "null"]
        default: null
      column:
        description: "Population column; null means the CBS default ('aantal_inwoners' for cbs_grid, 'AANT_INW' for cbs_polygons and dasymetric). Not used by raster."
        type: [string, "null"]
        default: null
      layer:
        description: Layer name inside the census file; null for its first layer.
        type: [string, "null"]
        default: null
      secret_value:
        description: Persons assigned to an area whose population carries a CBS secret/no-data code (grid -99995…-99999, polygons -99999995…-99999999). 0 treats them as empty.
        type: number
        minimum: 0
        default: 0
      uniform_density_per_km2:
        description: Density for source 'uniform' (persons/km²), spread over the whole extent.
        type: number
        minimum: 0
        default: 5000
      supersample:
        description: Sub-cells per cell side used to compute the area share of each polygon in cells it cuts (polygon sources only).
        type: integer
        minimum: 1
        maximum: 20
        default: 5
      supplement_path:
        description: "A second census file of areas (read as cbs_polygons) around the first, for census.source cbs_polygons or dasymetric, e.g. the neighbouring municipalities' wijken around a city's buurten. Its areas whose representative point lies inside the first file's areas are dropped (counted there); the others are clipped to outside them, keeping their residents per m². Relative to the repository root; null for none."
        type: [string, "null"]
        default: null
      supplement_column:
        description: "Population column of census.supplement_path; null means 'AANT_INW'."
        type: [string, "null"]
        default: null
      raster_units:
        description: "What a cell of the census.source 'raster' file holds: 'persons_per_cell' (e.g. WorldPop counts) or 'persons_per_km2' (a density, turned into persons with each source cell's area in EPSG:28992)."
        type: string
        enum: [persons_per_cell, persons_per_km2]
        default: persons_per_cell
      landcover_path:
        description: Land-cover raster for census.source 'dasymetric' (single band, integer class codes, any CRS; e.g. ESA WorldCover); relative to the repository root. Where it says nothing (outside its extent, or nodata) residents are spread uniformly, each area's residents first split by area between its covered and uncovered parts; an area whose covered part has no weighted cell is spread uniformly over its non-water part. The log names these areas.
        type: [string, "null"]
        default: null
      landcover_min_coverage:
        description: "For census.source 'dasymetric': an area of which the land cover covers less than this share (of its in-extent area) is spread uniformly over all of it, not weighted on the strip the land cover covers (e.g. a neighbouring municipality's generalised outline overlapping a city's land cover); the log and population_summary.json (areas_mostly_outside_landcover) name these areas. 0 weights every covered part."
        type: number
        minimum: 0
        maximum: 1
        default: 0.5
      landcover_weights:
        description: "Weight of each land-cover class for 'dasymetric' (dimensionless, relative), as a list of {class, weight}; classes not listed weigh 0 and permanent water (class 80) always weighs 0. The default is ESA WorldCover built-up (50) only."
        type: array
        default: [{class: 50, weight: 1.0}]
        items:
          description: One land-cover class and its weight.
          type: object
          additionalProperties: false
          required: [class, weight]
          default: {class: 50, weight: 1.0}
          properties:
            class: {description: "Land-cover class code of the raster (ESA WorldCover: 10 tree cover, 20 shrubland, 30 grassland, 40 cropland, 50 built-up, 60 bare, 70 snow and ice, 80 permanent water, 90 herbaceous wetland, 95 mangroves, 100 moss and lichen)", type: integer, minimum: 0, maximum: 255, default: 50}
            weight: {description: Weight of the class (relative; 0 puts no resident on it), type: number, minimum: 0, default: 1.0}
      synthetic:
        description: Calibration targets of the synthetic Delft-like city.
        type: object
        additionalProperties: false
        default: {}
        properties:
          residents_in_radius:
            description: Residents whose 5 m cell centre lies within scenario.service_radius_m of the hub (Blom 120,838).
            type: number
            minimum: 0
            default: 120838
          residents_in_square:
            description: Residents in the scenario.square_side_m square around the hub (He ~130,000).
            type: number
            minimum: 0
            default: 130000
          grid_cell_m:
            description: Side of the CBS-style squares written to the synthetic GeoPackage (m); must divide the extent.
            type: number
            exclusiveMinimum: 0
            default: 100
  wind:
    description: Wind input, converted from the measurement height to the 120 m reference height (Blom) by a power law.
    type: object
    additionalProperties: false
    default: {}
    properties:
      source:
        description: "'synthetic' (a KNMI-format record generated from the seed with the Rotterdam statistics), 'knmi' (a KNMI hourly station file), 'csv' (a plain CSV of UTC time, direction the wind comes from and mean speed, columns wind.csv_columns), 'era5' (an ERA5-style NetCDF of 10 m u10 / v10, read at the grid point nearest scenario.hub_xy) or 'calm' (no wind at all)."
        type: string
        enum: [synthetic, knmi, csv, era5, calm]
        default: synthetic
      path:
        description: Wind file for source 'knmi' (official layout with header, or bare CSV STN,YYYYMMDD,HH,DD,FH), 'csv' (a header line, then one row per hour) or 'era5' (NetCDF 3, which scipy reads; variables u10, v10 in m/s on dims time or valid_time, latitude, longitude); relative to the repository root.
        type: [string, "null"]
        default: null
      era5_max_distance_km:
        description: "Wind source 'era5': the farthest the file's grid point nearest the hub may lie from it (km, geodesic); a file of another region is refused before any job, naming the point and its distance. ERA5's 0.25° grid has a point within 20 km of any hub."
        type: number
        exclusiveMinimum: 0
        default: 50
      measurement_height_m:
        description: Height of the anemometer (m); KNMI measures at 10 m, ERA5's u10 / v10 are at 10 m.
        type: number
        exclusiveMinimum: 0
        default: 10
      shear_exponent:
        description: Power-law wind-shear exponent α in w(z) = w_120 (z / 120 m)^α, also used to convert the measured wind to 120 m (0.27 for an urban surface).
        type: number
        minimum: 0
        maximum: 1
        default: 0.27
      cutoff_speed_ms:
        description: No flight starts when the wind at 120 m exceeds this (m/s); such hours are flagged, not deleted.
        type: number
        exclusiveMinimum: 0
        default: 10
      csv_columns:
        description: Column names of the wind.source 'csv' file.
        type: object
        additionalProperties: false
        default: {}
        properties:
          time:
            description: "UTC time of the hour (ISO 8601, e.g. 2017-01-01T13:00; an explicit offset is converted to UTC)."
            type: string
            default: time_utc
          direction:
            description: Direction the wind comes FROM in degrees true (360 = N, 90 = E; 0 = calm and 990 = variable, as KNMI writes them).
            type: string
            default: dd_deg
          speed:
            description: Mean wind speed at wind.measurement_height_m (m/s).
            type: string
            default: speed_ms
      synthetic:
        description: Statistics of the synthetic wind record (defaults are the facts of KNMI station 344 Rotterdam, 2013–2018).
        type: object
        additionalProperties: false
        default: {}
        properties:
          first_year:
            description: First calendar year of the record.
            type: integer
            minimum: 1900
            default: 2013
          last_year:
            description: Last calendar year of the record (inclusive).
            type: integer
            minimum: 1900
            default: 2018
          station:
            description: Station number written in the STN column.
            type: integer
            minimum: 0
            default: 344
          weibull_k:
            description: Weibull shape of the hourly mean speed at measurement height.
            type: number
            exclusiveMinimum: 0
            default: 1.86
          weibull_c_ms:
            description: Weibull scale of the hourly mean speed at measurement height (m/s).
            type: number
            exclusiveMinimum: 0
            default: 4.9
          sector_shares:
            description: Share of hours per 30° sector the wind comes FROM, starting with the sector centred on N (345°–15°), clockwise; 12 values summing to 1.
            type: array
            items: {type: number, minimum: 0, maximum: 1}
            minItems: 12
            maxItems: 12
            default: [0.063, 0.061, 0.081, 0.068, 0.038, 0.061, 0.126, 0.135, 0.142, 0.107, 0.058, 0.060]
          calm_share:
            description: Share of calm hours (DD = 0, FH = 0).
            type: number
            minimum: 0
            maximum: 1
            default: 0.016
          variable_share:
            description: Share of hours with variable direction (DD = 990).
            type: number
            minimum: 0
            maximum: 1
            default: 0.003
          speed_autocorrelation:
            description: Lag-1 (hour-to-hour) autocorrelation of the Gaussian process behind the hourly speed.
            type: number
            minimum: 0
            exclusiveMaximum: 1
            default: 0.95
          direction_autocorrelation:
            description: Lag-1 autocorrelation of the Gaussian process behind the hourly direction.
            type: number
            minimum: 0
            exclusiveMaximum: 1
            default: 0.98
  model:
    description: Third-party-risk model parameters (Blom 2021 Table 1 and §6.1).
    type: object
    additionalProperties: false
    default: {}
    properties:
      failure_rate_per_h:
        description: Rate λ of failures leading to a ballistic descent, per flight hour.
        type: number
        minimum: 0
        default: 3.42e-4
      runs_per_second:
        description: Crash runs per second of nominal flight time, K_i = ceil(T_i × runs_per_second), unless runs_per_flight is set.
        type: number
        exclusiveMinimum: 0
        default: 1.0
      runs_per_flight:
        description: A fixed number K of crash runs per flight (or per OD path); null uses runs_per_second.
        type: [integer, "null"]
        minimum: 1
        default: null
      nav_sigma_h_m:
        description: Standard deviation of the horizontal position error at failure, each axis (m).
        type: number
        minimum: 0
        default: 3.68
      nav_sigma_v_m:
        description: Standard deviation of the vertical position error at failure (m).
        type: number
        minimum: 0
        default: 7.65
      vel_sigma_h_ms:
        description: Standard deviation of the horizontal velocity error at failure, each axis (m/s).
        type: number
        minimum: 0
        default: 2.0
      vel_sigma_v_ms:
        description: Standard deviation of the vertical velocity error at failure (m/s).
        type: number
        minimum: 0
        default: 2.0
      cd_mean:
        description: Mean of the drag coefficient C_D, drawn per crash run.
        type: number
        minimum: 0
        default: 0.7
      cd_sd:
        description: Standard deviation of C_D.
        type: number
        minimum: 0
        default: 0.2
      cd_min:
        description: C_D draws below this are redrawn.
        type: number
        minimum: 0
        default: 0.05
      gravity_ms2:
        description: Gravitational acceleration (m/s²).
        type: number
        exclusiveMinimum: 0
        default: 9.81
      air_density_kgm3:
        description: Air density ρ_air (kg/m³).
        type: number
        exclusiveMinimum: 0
        default: 1.225
      fatality_a_j:
        description: Impact energy at which the RCC/Feinstein fatality probability is 1/2 (J); Blom 101.6, He's text 103.
        type: number
        exclusiveMinimum: 0
        default: 101.6
      fatality_b:
        description: Spread b of ln E in the fatality model P(F|E) = Φ((ln E − ln a)/b).
        type: number
        exclusiveMinimum: 0
        default: 0.538
      wind_speed_factor:
        description: Factor on every wind speed in the descent, direction kept (He Experiment III); the departure cut-off still applies to the recorded wind.
        type: number
        minimum: 0
        default: 1.0
      shelter:
        description: "Probability P(S) that a person is sheltered from a crash (docs/model.md §5): a number (the constant P(S) everywhere; Blom's 0.9), {landcover: {path, classes, other, outside}} (P(S) per land-cover class) or {raster: <path>, outside} (a GeoTIFF of P(S)). A spatial P(S) goes onto the analysis grid by exact area weights (results/<scenario>/inputs/shelter.tif, rule rasterize_shelter) and enters CGRf and FN as the exposed population (population × (1 − P(S))); IR is for an unsheltered person (Blom) and does not depend on it. Formerly model.shelter_probability."
        default: 0.9
        oneOf:
          - description: The constant P(S) everywhere.
            type: number
            minimum: 0
            maximum: 1
            default: 0.9
          - description: P(S) per land-cover class.
            type: object
            additionalProperties: false
            required: [landcover]
            properties:
              landcover:
                description: A land-cover raster of integer classes and the P(S) of each class.
                type: object
                additionalProperties: false
                required: [classes]
                properties:
                  path: {description: "Land-cover raster (single band, integer class codes, any CRS; e.g. ESA WorldCover), relative to the repository root; null: census.landcover_path.", type: [string, "null"], default: null}
                  classes:
                    description: "P(S) of each land-cover class, as a list of {class, probability}; each class at most once. Example (ESA WorldCover, config/examples/delft-landcover-shelter.yaml): 50 built-up 0.9, 10 trees 0.5, 30 grassland 0.0, 80 water 1.0 (nobody there)."
                    type: array
                    items:
                      description: One land-cover class and its P(S).
                      type: object
                      additionalProperties: false
                      required: [class, probability]
                      properties:
                        class: {description: Land-cover class code of the raster, type: integer, minimum: 0, maximum: 255}
                        probability: {description: P(S) of the class, type: number, minimum: 0, maximum: 1}
                  other: {description: P(S) of a class not listed in classes., type: number, minimum: 0, maximum: 1, default: 0.0}
                  outside: {description: "P(S) where the land cover says nothing (a grid cell, or part of one, off its extent or on its nodata).", type: number, minimum: 0, maximum: 1, default: 0.0}
          - description: A raster of P(S).
            type: object
            additionalProperties: false
            required: [raster]
            properties:
              raster: {description: "Single-band GeoTIFF of P(S) (values in [0, 1], any CRS and cell size), relative to the repository root.", type: string}
              outside: {description: P(S) off the raster or on its nodata., type: number, minimum: 0, maximum: 1, default: 0.0}
  profile:
    description: Nominal flight profile (Blom Fig 4).
    type: object
    additionalProperties: false
    default: {}
    properties:
      hover_height_m:
        description: Height of the vertical hover-ascent/-descent legs (m).
        type: number
        exclusiveMinimum: 0
        default: 50
      cruise_height_m:
        description: Outbound cruise height (m).
        type: number
        exclusiveMinimum: 0
        default: 120
      inbound_extra_height_m:
        description: The inbound leg cruises this much higher (m).
        type: number
        minimum: 0
        default: 10
  ua_types:
    description: UA types in use (Blom Table 1); each flight takes the lightest type whose payload capacity and range fit.
    type: array
    minItems: 1
    default:
      - {name: small, mass_kg: 2.7, payload_max_kg: 1.0, range_km: 15, cruise_speed_ms: 12, ascent_speed_ms: 7.5, descent_speed_ms: 6, frontal_area_m2: 0.1, planform_area_m2: 1.1, characteristic_dimension_m: 1.48, max_speed_ms: 15}
      - {name: large, mass_kg: 6.0, payload_max_kg: 3.0, range_km: 25, cruise_speed_ms: 20, ascent_speed_ms: 10, descent_speed_ms: 8, frontal_area_m2: 0.4, planform_area_m2: 3.9, characteristic_dimension_m: 2.79, max_speed_ms: 20}
    items:
      type: object
      additionalProperties: false
      required: [name, mass_kg, payload_max_kg, range_km, cruise_speed_ms, ascent_speed_ms, descent_speed_ms, frontal_area_m2, planform_area_m2]
      properties:
        name: {description: Type name, type: string, pattern: "^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$", default: small}
        mass_kg: {description: Empty mass m_UA (kg), type: number, exclusiveMinimum: 0, default: 2.7}
        payload_max_kg: {description: Payload capacity (kg), type: number, minimum: 0, default: 1.0}
        range_km: {description: Range (km), compared with the round-trip path length, type: number, exclusiveMinimum: 0, default: 15}
        cruise_speed_ms: {description: Horizontal cruise speed (m/s), type: number, exclusiveMinimum: 0, default: 12}
        ascent_speed_ms: {description: Vertical ascent speed (m/s), type: number, exclusiveMinimum: 0, default: 7.5}
        descent_speed_ms: {description: Vertical descent speed (m/s), type: number, exclusiveMinimum: 0, default: 6}
        frontal_area_m2: {description: Frontal (drag) area A_s (m²), type: number, minimum: 0, default: 0.1}
        planform_area_m2: {description: Planform area = crash impact area |A| (m²), type: number, minimum: 0, default: 1.1}
        characteristic_dimension_m: {description: "Maximum characteristic dimension (m) for the SORA 2.5 iGRC (Table 2): the largest distance between blade tips of a multirotor, the wingspan of a fixed wing. Needed by the SORA rules; a UA type without it is refused before any job.", type: number, exclusiveMinimum: 0, default: 1.48}
        max_speed_ms: {description: "Maximum speed (m/s) for the SORA 2.5 iGRC (Table 2): the maximum commanded airspeed the designer allows, not the mission's cruise speed. Needed by the SORA rules; a UA type without it is refused before any job.", type: number, exclusiveMinimum: 0, default: 15}
        descent_modes:
          description: "The descent modes after a failure and their probabilities (docs/model.md §4.4), which split the failure rate: ballistic (Blom's fall), parachute (needs the parachute block), gliding (a fixed wing; needs the glide block). They must add up to 1. Each run draws its mode from its own random key, so one type's modes do not change another type's runs."
          type: object
          additionalProperties: false
          default: {ballistic: 1.0}
          properties:
            ballistic: {description: Probability of a ballistic fall, type: number, minimum: 0, maximum: 1, default: 0.0}
            parachute: {description: Probability that the failure triggers the parachute (it may still fail to deploy), type: number, minimum: 0, maximum: 1, default: 0.0}
            gliding: {description: Probability of an unpowered glide, type: number, minimum: 0, maximum: 1, default: 0.0}
        parachute:
          description: The recovery parachute of the parachute mode (docs/model.md §4.4).
          type: object
          additionalProperties: false
          default: {}
          required: [canopy_cd_area_m2, deploy_delay_s]
          properties:
            canopy_cd_area_m2: {description: "Drag area C_D·A of the open canopy with the UA under it (the system, m²); the sink rate is sqrt(2 m g / (ρ C_D A)), m the mass at the failure", type: number, exclusiveMinimum: 0, default: 2.4}
            deploy_delay_s:
              description: "Time from the failure to the deployment (s): a number (fixed) or [low, high] (uniform, drawn per run)"
              default: [0.5, 2.0]
              oneOf:
                - {type: number, minimum: 0}
                - {type: array, items: {type: number, minimum: 0}, minItems: 2, maxItems: 2}
            inflation_s: {description: "Inflation time (s) after the deployment, over which the drag grows linearly to the open canopy's", type: number, minimum: 0, default: 0.5}
            failure_probability: {description: Probability that the parachute does not deploy (the fall stays ballistic), type: number, minimum: 0, maximum: 1, default: 0.0}
            min_height_m: {description: "Minimum effective height (m): a failure below it falls ballistically (the canopy cannot help)", type: number, minimum: 0, default: 0.0}
        glide:
          description: The unpowered glide of a fixed-wing UA type (the gliding mode; docs/model.md §4.4); its span is characteristic_dimension_m.
          type: object
          additionalProperties: false
          default: {}
          required: [airspeed_ms, glide_ratio]
          properties:
            airspeed_ms: {description: Airspeed of the glide (m/s), type: number, exclusiveMinimum: 0, default: 16.0}
            glide_ratio: {description: "Glide ratio L/D (horizontal over vertical distance in still air)", type: number, exclusiveMinimum: 0, default: 8.0}
            friction_coefficient: {description: Friction coefficient of the slide after the impact (the JARUS critical-area model; casex's default), type: number, exclusiveMinimum: 0, default: 0.65}
  sora:
    description: "The SORA 2.5 intrinsic ground-risk class beside the TPR indicators (docs/model.md §12): per He route and for Blom's service area, the iGRC from the UA column (ua_types characteristic_dimension_m, max_speed_ms) and the highest population density in the iGRC footprint (the flight geography buffered by the operational-volume half-width plus the ground-risk buffer)."
    type: object
    additionalProperties: false
    default: {}
    properties:
      buffer_rule:
        description: "The ground-risk buffer the iGRC uses: 'simulation' (the distance from the track within which buffer_share of the simulated crash impacts fall) or 'one_to_one' (SORA's 1:1 rule: the maximum flight height plus half the characteristic dimension). Both are reported either way."
        type: string
        enum: [simulation, one_to_one]
        default: simulation
      buffer_share:
        description: Share of the crash impacts the simulated ground-risk buffer contains (its quantile of the impacts' distance from the nominal track).
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.99
      buffer_runs:
        description: Crash runs measuring the simulated buffer, per UA type and mode, split evenly over buffer_headings straight reference round trips; more runs narrow the buffer's 95 % interval.
        type: integer
        minimum: 100
        default: 40000
      buffer_headings:
        description: Headings (evenly spaced) of the straight reference round trips whose crash runs measure the buffer (the wind rose is not even, so one heading would not do).
        type: integer
        minimum: 1
        default: 8
      reference_length_m:
        description: One-way length (m) of each reference round trip from the hub.
        type: number
        exclusiveMinimum: 0
        default: 1500
      operational_volume_half_width_m:
        description: "Half-width (m) of the operational volume (flight geography plus contingency volume) around a route or the service area, before the ground-risk buffer: an assumption, about 3 x model.nav_sigma_h_m (SORA gives no number)."
        type: number
        minimum: 0
        default: 11
      flight_geography_half_width_m:
        description: "Half-width (m) of the flight geography, the inner part of the operational volume where the UA flies in normal operation; the rest of operational_volume_half_width_m is the contingency volume's lateral margin. At most operational_volume_half_width_m. An assumption: about 2 x model.nav_sigma_h_m, the band that holds 95 % of the cross-track navigation error. Written with the other volumes to sora_volumes.kml and sora_volumes.geojson."
        type: number
        exclusiveMinimum: 0
        default: 7
      contingency_height_m:
        description: "Height (m) of the contingency volume above the flight geography's ceiling (the route's maximum height above ground): the vertical contingency margin of sora_volumes.kml (altitude error, reaction and manoeuvre heights; an assumption)."
        type: number
        minimum: 0
        default: 15
      density_cell_m:
        description: "Side (m) of the population-density cells whose highest density sets the iGRC row; null: SORA 2.5 Table 4 by the maximum flight height (200 m up to 500 ft). A multiple of scenario.cell_size_m."
        type: [number, "null"]
        exclusiveMinimum: 0
        default: null
      controlled_ground_area:
        description: Treat the footprint as a controlled ground area (Table 2's first row, only involved persons present) whatever its density.
        type: boolean
        default: false
  intents:
    description: "Each route as an ASTM F3548-21 operational intent (intents/<leg>/<route_id>.json beside the plans; docs/model.md §12): one 4D volume per segment of the nominal profile, its outline the segment's track buffered by sora.flight_geography_half_width_m, its altitudes on the WGS 84 ellipsoid, its times from the profile."
    type: object
    additionalProperties: false
    default: {}
    properties:
      start_time_utc:
        description: "When the delivery starts (RFC 3339, UTC, ending in Z): the intents are a template of one flight, to be moved to the flight's own time; F3548 refuses volumes that end in the past."
        type: string
        default: "2027-01-04T09:00:00Z"
      ground_height_wgs84_m:
        description: "Height (m) of the ground above the WGS 84 ellipsoid, added to the profile's heights above ground (the pipeline has no terrain or geoid model): for Delft about 43 m, NAP about 0 m plus the geoid's 43 m. Set it for your own city."
        type: number
        default: 43.0
      vertical_margin_m:
        description: Margin (m) below and above each segment's lowest and highest point (not below the ground).
        type: number
        minimum: 0
        default: 10
      time_margin_s:
        description: Margin (s) before each segment's nominal start and after its nominal end.
        type: number
        minimum: 0
        default: 30
  map:
    description: "The scenario's interactive map (results/<scenario>/map.html, docs/outputs.md). Without a basemap it is one file that opens offline, its context drawn from the shipped data (census outlines, water from the land cover)."
    type: object
    additionalProperties: false
    default: {}
    properties:
      basemap_url:
        description: "An optional basemap drawn under the risk layers: a tile service that takes a bounding box in scenario.crs, given as an http(s) URL holding the placeholders {XMIN}, {YMIN}, {XMAX} and {YMAX} (m in scenario.crs), which the page fills for each 256 x 256 px tile, e.g. a WMS 1.3.0 GetMap request with CRS=<scenario.crs>, BBOX={XMIN},{YMIN},{XMAX},{YMAX}, WIDTH=256 and HEIGHT=256 (for the Netherlands in EPSG:28992, PDOK's BRT Achtergrondkaart WMS). The page then loads the tiles from that service when it is opened (the network is needed for them, nothing else). null (default): no basemap."
        type: [string, "null"]
        pattern: "^https?://[A-Za-z0-9._~:/?#@!$&()*+,;=%{}\\[\\]-]+$"
        maxLength: 2000
        default: null
      basemap_attribution:
        description: "The basemap's attribution, shown in the map's corner as plain text (most tile services' licences require it), e.g. 'Kaartgegevens (c) Kadaster'. Not used without map.basemap_url."
        type: string
        maxLength: 200
        default: ""
  simulation:
    description: How the crash Monte Carlo is split into jobs and sized (science, not resources).
    type: object
    additionalProperties: false
    default: {}
    properties:
      chunk_size_flights:
        description: Blom flights per simulation job (one Zarr store each); results do not depend on it.
        type: integer
        minimum: 1
        default: 200000
      he_runs_per_second:
        description: Crash runs per second of nominal duration for each shared He OD path (each run draws its own wind hour); K = ceil(T × this).
        type: number
        exclusiveMinimum: 0
        default: 50
      fn_max:
        description: Largest group size n of the FN curve.
        type: integer
        minimum: 1
        maximum: 100
        default: 10
      estimator:
        description: >-
          Estimator of the Blom chunk jobs from the same crash runs. histogram is the paper's
          (each run scores the cell of its drawn impact). smoothed integrates the horizontal
          navigation error out (each run spread over the cells by the exact cell integrals of
          N(0, nav_sigma_h_m²) around its impact without that error) for the IR grids, their
          replicate groups and CGRf, with the same expectation and a lower variance; FN and
          the runs outside the raster are scored as by histogram (docs/model.md §6.7). Path
          simulations (He, the operator's routes, volume-aware plans) use
          simulation.path_estimator instead.
        type: string
        enum: [histogram, smoothed]
        default: histogram
      path_estimator:
        description: >-
          Estimator of the path simulations (He's ratios and Experiment III, the operator's
          routes, the volume-aware plans and their surrogate) from the same stored crash runs.
          track (the default) spreads each run failing in a level cruise segment along the
          line of impact points it would have had failing anywhere else in that segment (the
          failure time integrated out within the segment, every other draw kept), and each run
          failing in a hover, climb or descent over the cells by the exact cell integrals of its
          horizontal navigation error (N(0, model.nav_sigma_h_m²), integrated out as by
          simulation.estimator smoothed), for the IR grids, their replicate groups and CGRf: the
          histogram's expectation with a far lower variance, so that the contour areas and
          residents converge at the default run count. histogram is
          the papers' (each run scores the cell of its drawn impact). FN, the runs outside the
          raster and the route profiles are scored as by histogram (docs/model.md §6.9).
        type: string
        enum: [histogram, track]
        default: track
      track_piece_m:
        description: >-
          Length (m) of the pieces of a level cruise segment over which the track estimator
          spreads a run (each segment cut into max(1, round(length / this)) equal pieces; the
          run spread over the piece it failed in). Any value keeps the histogram's expectation;
          longer pieces give the cells less noise but more correlation along the track, which
          widens the contour intervals (docs/model.md §6.9).
        type: number
        exclusiveMinimum: 0
        default: 200
  plan:
    description: Risk-aware path planning (He 2022 eq. 7) on a coarser planning grid.
    type: object
    additionalProperties: false
    default: {}
    properties:
      cell_m:
        description: Side of a planning-grid cell (m); must be a multiple of scenario.cell_size_m and divide the extent.
        type: number
        exclusiveMinimum: 0
        default: 50
      ratios:
        description: "Risk-weight ratios ω_r:ω_l to plan, as 'a:b' with a, b >= 0 not both 0 (0:1 is the straight path). Cost per metre = w_r·ρ/ρ_ref + w_l with w_r + w_l = 1 and ρ_ref the mean density of the service area."
        type: array
        minItems: 1
        items: {type: string, description: "a ratio 'a:b' of two non-negative numbers (no negative weights)", default: "1:1", pattern: "^[0-9]+(\\.[0-9]+)?:[0-9]+(\\.[0-9]+)?$"}
        default: ["0:1", "1:4", "1:1", "4:1", "1:0"]
      simplify_tol_cells:
        description: Douglas-Peucker tolerance (planning cells) when simplifying a raster path to waypoints; accepted only if the path cost changes by at most max_cost_change.
        type: number
        minimum: 0
        default: 0.5
      max_cost_change:
        description: Largest relative change of a path's cost that simplification may cause.
        type: number
        minimum: 0
        maximum: 1
        default: 0.01
  demand:
    description: Flight demand of the two papers' scenarios.
    type: object
    additionalProperties: false
    default: {}
    properties:
      blom:
        description: Blom 2021 Step 0.
        type: object
        additionalProperties: false
        default: {}
        properties:
          parcels_per_person_per_year:
            description: Deliveries per resident per year inside the service radius (Blom 13.1); > 0, a Blom scenario without flights has no risk to compute.
            type: number
            exclusiveMinimum: 0
            default: 13.1
          n_flights:
            description: Explicit number of flights per year, at least 1 (overrides parcels × residents; Blom N = 1,582,985); null to derive it.
            type: [integer, "null"]
            minimum: 1
            default: null
          payload_min_kg:
            description: Lower bound of the uniform payload distribution (kg).
            type: number
            minimum: 0
            default: 0.1
          payload_max_kg:
            description: Upper bound of the uniform payload distribution (kg).
            type: number
            minimum: 0
            default: 2.2
      hourly_profile:
        description: "Share of the day's flights in each local clock hour 0-23 (time_of_day.timezone), 24 shares summing to 1; null is flat, every hour alike (the papers' flights: a wind hour drawn uniformly from the record). Used by the time_of_day target (docs/model.md §14): each flight's wind hour is drawn from the record's hours of its clock hour, with the same random number as the papers' draw; the papers' own targets keep their flights."
        type: [array, "null"]
        minItems: 24
        maxItems: 24
        items: {type: number, minimum: 0, description: share of the day's flights in the hour, default: 0.0416667}
        default: null
      he:
        description: He 2022 Step 0.
        type: object
        additionalProperties: false
        default: {}
        properties:
          service_radius_m:
            description: He service radius (m).
            type: number
            exclusiveMinimum: 0
            default: 3100
          od_cell_m:
            description: Side of the OD grid cells (m).
            type: number
            exclusiveMinimum: 0
            default: 500
          density_threshold_per_km2:
            description: A cell is a destination when its mean density exceeds this (persons/km²).
            type: number
            minimum: 0
            default: 2000
          packages_per_person_per_year:
            description: Packages per resident per year (He Experiment I uses 1).
            type: number
            minimum: 0
            default: 1.0
          payload_kg:
            description: Payload of every He outbound flight (kg); He flies the small UA at 3.7 kg all-up.
            type: number
            minimum: 0
            default: 1.0
          ua_type:
            description: Name of the UA type (from ua_types) that flies every He flight.
            type: string
            default: small
          volume_sweep_packages_per_person:
            description: He Experiment II volumes (packages per person per year). The runs of the sweep's ratio are reused; only the flight weights scale.
            type: array
            minItems: 1
            items: {type: number, exclusiveMinimum: 0, description: packages per person per year, default: 1.0}
            default: [0.1, 0.5, 1, 2, 5, 10]
          volume_sweep_ratio:
            description: The risk-weight ratio (one of plan.ratios) of He Experiment II and III.
            type: string
            default: "1:1"
          sensitivity:
            description: He Experiment III, one sweep per parameter at volume_sweep_ratio. failure_rate_per_h, fatality_a_j and fatality_b reuse the stored crash runs; cd_mean, frontal_area_m2 (of the He UA type) and wind_speed_factor re-simulate. A value equal to the configuration's own is the volume_sweep_ratio's simulation itself, not repeated.
            type: object
            additionalProperties: false
            default: {}
            properties:
              failure_rate_per_h: {description: λ values (per flight hour), type: array, items: {type: number, minimum: 0, description: per flight hour, default: 3.42e-4}, default: [1.5e-3, 2.564e-4, 4.382e-5, 7.489e-6, 1.28e-6]}
              cd_mean: {description: mean C_D values, type: array, items: {type: number, minimum: 0, description: mean drag coefficient, default: 0.7}, default: [0.1, 0.4, 0.7, 1.0, 1.3]}
              frontal_area_m2: {description: frontal area values (m²), type: array, items: {type: number, minimum: 0, description: m², default: 0.1}, default: [0.1, 0.175, 0.25, 0.325, 0.4]}
              wind_speed_factor: {description: factors on the wind speed, type: array, items: {type: number, minimum: 0, description: factor, default: 1.0}, default: [0.5, 0.75, 1.0, 1.25, 1.5]}
              fatality_a_j: {description: a values (J), type: array, items: {type: number, exclusiveMinimum: 0, description: J, default: 101.6}, default: [53, 103, 153, 203, 253]}
              fatality_b: {description: b values, type: array, items: {type: number, exclusiveMinimum: 0, description: spread of ln E, default: 0.538}, default: [0.138, 0.338, 0.538, 0.738, 0.938]}
  operation:
    description: "The operator's own network (README, 'Your own routes'): hubs and a route file, evaluated by the same crash Monte Carlo as He's paths (an hour of the wind record drawn per run, simulation.he_runs_per_second runs per second of flight). Results go to results/<scenario>/operation/. Target: snakemake operation (also part of the default target when operation.routes.path is set)."
    type: object
    additionalProperties: false
    default: {}
    properties:
      hubs:
        description: "The operator's hubs, each {name, xy: [x, y] in metres of scenario.crs} or {name, lonlat: [longitude, latitude]}; a route starts at one of them. null: one hub named 'hub' at scenario.hub_xy."
        type: [array, "null"]
        minItems: 1
        default: null
        items:
          type: object
          additionalProperties: false
          required: [name]
          properties:
            name: {description: "Hub name (letters, digits, '-', '_'), unique.", type: string, pattern: "^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$", default: hub}
            xy: {description: "[x, y] in metres of scenario.crs (give this or lonlat).", type: [array, "null"], items: {type: number}, minItems: 2, maxItems: 2, default: null}
            lonlat: {description: "[longitude, latitude] in degrees (WGS 84), instead of xy.", type: [array, "null"], items: {type: number}, minItems: 2, maxItems: 2, default: null}
      service_areas:
        description: "Service areas instead of the service discs: a polygon layer (GeoPackage or GeoJSON; any CRS the file declares) whose features each name a hub of operation.hubs in hub_field. A cell is served by the area holding its centre; Blom destinations are drawn from the cells of every area (the residents there give N when demand.blom.n_flights is null) and flown from their area's hub, He OD cells are served by the area holding their centre, and the area and resident shares of indicators.json are of the areas. Areas must not overlap. null: each destination is flown from its nearest hub within scenario.service_radius_m (Blom) or demand.he.service_radius_m (He)."
        type: object
        additionalProperties: false
        default: {}
        properties:
          path:
            description: Service-area file relative to the repository root (null = the service discs).
            type: [string, "null"]
            default: null
          layer:
            description: GeoPackage layer of the areas (null = the only or first layer).
            type: [string, "null"]
            default: null
          hub_field:
            description: The field naming each area's hub.
            type: string
            minLength: 1
            default: hub
      routes:
        description: The route file and the defaults of its routes.
        type: object
        additionalProperties: false
        default: {}
        properties:
          path:
            description: "Route file relative to the repository root: a GeoJSON or GeoPackage of LineStrings (one feature per route; properties route, flights_per_year, ua_type, optional cruise_height_m, payload_kg, hub, legs), or a folder of QGroundControl .plan and KML files (one route per file, named by its stem) with a routes.csv of the same columns (route = the file stem). Each route is flown as a delivery round trip from its hub (the first vertex) to its last vertex and back, or as one leg of it (legs: round_trip, the default, outbound or return); its runs depend only on its name and the seed. null: no operator network."
            type: [string, "null"]
            default: null
          layer:
            description: GeoPackage layer of the routes (null = the only or first layer).
            type: [string, "null"]
            default: null
          ua_type:
            description: "UA type (from ua_types) of the routes that give none (null: every route must give ua_type)."
            type: [string, "null"]
            default: null
          payload_kg:
            description: Outbound payload (kg) of the routes that give no payload_kg; inbound legs fly empty.
            type: number
            minimum: 0
            default: 1.0
          hub_snap_m:
            description: "A route starts at the hub within this distance (m) of its first vertex (or at the hub it names, which must be this close); its first vertex is moved onto the hub."
            type: number
            exclusiveMinimum: 0
            default: 50
  convergence:
    description: "The convergence study (target: snakemake convergence; not part of the default target): the Blom scenario and He Experiment I again at each run count below, with the same sampled demand and plans (only K_i = ceil(T_i x runs per second) changes, and for the he2022_histogram rows the estimator; the runs of a lower count are the first runs of a higher one). A count equal to the config's own (model.runs_per_second, simulation.he_runs_per_second, with the config's estimator) is the default target's result. Results in results/<scenario>/convergence/."
    type: object
    additionalProperties: false
    default: {}
    properties:
      blom_runs_per_second:
        description: Values of model.runs_per_second (crash runs per second of flight) at which the Blom scenario is simulated; 1 is Blom's own K_i = ceil(T_i / 1 s).
        type: array
        minItems: 1
        items: {type: number, exclusiveMinimum: 0, description: runs per second of flight, default: 1}
        default: [0.25, 0.5, 1, 2, 4]
      he_runs_per_second:
        description: "Values of simulation.he_runs_per_second (crash runs per second of path) at which the He Experiment I ratios are simulated with the config's simulation.path_estimator (track by default); 50 is this pipeline's default, 200 four times it. He states no count."
        type: array
        minItems: 1
        items: {type: number, exclusiveMinimum: 0, description: runs per second of path, default: 50}
        default: [5, 25, 50, 100, 200]
      he_histogram_runs_per_second:
        description: "Values of simulation.he_runs_per_second at which He Experiment I is simulated again with simulation.path_estimator histogram (the papers' estimator), beside the config's own (its rows have study he2022_histogram); 500 is the highest this machine affords in the study (about 3 minutes and 3 GB of stored runs for the longest ratio). Empty: the config's estimator only."
        type: array
        items: {type: number, exclusiveMinimum: 0, description: runs per second of path, default: 50}
        default: [5, 25, 50, 100, 500]
  volume_aware:
    description: "Volume-aware planning (target: snakemake volume_aware; not part of the default target; docs/model.md section 9.2): each He OD pair may split its flights over the ratio sweep's paths; the plan at the base volume and the plan at the largest volume meeting both criteria are chosen from the ratios' stored runs (the surrogate), then simulated again with fresh random keys (the crash Monte Carlo that the reported numbers come from). Results in results/<scenario>/he2022/volume_aware/."
    type: object
    additionalProperties: false
    default: {}
    properties:
      hub_zone_m:
        description: Radius (m) around the hub where every flight climbs out and lands, left out of the IR criterion and of the area the plan is scored on.
        type: number
        minimum: 0
        default: 100
      extra_ratios:
        description: "Risk-weight ratios planned (plan_he_paths with the plan section's other keys) and simulated only as the planner's candidates, beside plan.ratios (a ratio already in plan.ratios is not repeated); empty: the ratio sweep's paths alone."
        type: array
        items: {type: string, pattern: "^[0-9.]+:[0-9.]+$", description: "a ratio w_r:w_l", default: "1:2"}
        default: ["1:19", "1:9", "1:2", "2:1", "9:1"]
      method:
        description: "How the base-volume plan is chosen: area_search (local search on the area with IR > 1e-6 itself, under the caps below) or reweighted_l1 (the linear programme of volume_plan.plan_volume_aware on the exceedance, CGR cap only; slow on a real grid)."
        type: string
        enum: [area_search, reweighted_l1]
        default: area_search
      area_cells:
        description: "The cells whose area with IR > 1e-6 the plan minimises, outside the hub zone: all (He's contour area) or populated (the IR criterion's cells)."
        type: string
        enum: [all, populated]
        default: all
      cgr_cap_ratio:
        description: The ratio (one of plan.ratios) whose annual CGR caps the plan's; null caps it at the criterion C zeta(2) = 1.645e-3.
        type: [string, "null"]
        default: "1:1"
      residents_cap_ratio:
        description: The ratio (one of plan.ratios) whose residents with IR > 1e-6 (outside the hub zone) cap the plan's; null for no cap.
        type: [string, "null"]
        default: "0:1"
      start_ratio:
        description: The ratio whose plan starts the cap-constrained search (it must meet the caps).
        type: string
        default: "1:1"
      cgr_prices:
        description: Prices (km2 of area per fatality a year of annual CGR) of the uncapped searches from every ratio that trace the area-CGR front; the feasible result of least area is polished under the caps. Empty for the capped search alone.
        type: array
        items: {type: number, exclusiveMinimum: 0, description: km2 per fatality a year, default: 1000}
        default: [750, 1000, 1250, 1500]
      share_steps:
        description: Shares of an OD pair's flights move in steps of 1 / share_steps (or a candidate's whole share).
        type: integer
        minimum: 1
        default: 4
      max_sweeps:
        description: Most sweeps over the OD pairs of one search.
        type: integer
        minimum: 1
        default: 100
      key_offset:
        description: "The plan's flight ids (the keys of its random draws) are dest_id + key_offset x (1 + the candidate's index in plan.ratios), so that its Monte Carlo draws runs independent of the stored runs the planner was fitted to (keyed by dest_id); 0 reuses those keys (only valid with one path per OD pair)."
        type: integer
        minimum: 0
        default: 1000000000
  mitigations:
    description: "The mitigations study (target: snakemake mitigations; not part of the default target; docs/model.md §13): the Blom scenario and He's plan of he_ratio under each variant, with the default run's demand, plans and random keys. Results in results/<scenario>/mitigations/<variant>/."
    type: object
    additionalProperties: false
    default: {}
    properties:
      variants:
        description: "Variant name -> an overlay on the config: 'ua_types' maps a UA type's name to the keys it changes (descent_modes, parachute, glide, ...), any other section is merged key by key (e.g. model.shelter). An empty overlay is the default run itself (not simulated again). Names: letters, digits, '-' and '_'."
        type: object
        propertyNames: {pattern: "^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$"}
        additionalProperties: {type: object}
        minProperties: 1
        default: {ballistic: {}}
      blom_runs_per_second:
        description: "Crash runs per second of flight of the study's Blom simulations, every variant alike (a parachute descent costs about eight ballistic ones; at Blom's 1 per second the two parachute variants take about 40 min on 2 cores); null: model.runs_per_second. At the config's own count an empty variant is the default target itself."
        type: [number, "null"]
        exclusiveMinimum: 0
        default: 0.25
      he_ratio:
        description: The risk-weight ratio (one of plan.ratios) of the He plan the study simulates.
        type: string
        default: "1:1"
      sample_flights:
        description: Served Blom flights per UA type whose every crash run, under each variant, gives the share, mean impact energy and mean drift of each descent mode (descent_modes.csv).
        type: integer
        minimum: 1
        default: 200
  time_of_day:
    description: "Risk by time of day (target: snakemake time_of_day; not part of the default target; docs/model.md §14): the Blom scenario's flights, each at a clock hour (demand.hourly_profile), their crash runs scored against the population of their period; He's ratios and the operator's routes from their stored runs, each run at the clock hour of its wind hour. Results in results/<scenario>/time_of_day/."
    type: object
    additionalProperties: false
    default: {}
    properties:
      timezone:
        description: IANA time zone of the clock hours (the wind record's UTC stamps are converted to it, summer time included).
        type: string
        pattern: "^[A-Za-z][A-Za-z0-9_+-]*(/[A-Za-z0-9_+-]+)*$"
        default: Europe/Amsterdam
      periods:
        description: "The periods of the day and their clock hours 0-23 (local); every hour in exactly one period. Each period has one population raster."
        type: object
        minProperties: 1
        propertyNames: {pattern: "^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$"}
        additionalProperties:
          type: array
          items: {type: integer, minimum: 0, maximum: 23, description: a clock hour, default: 0}
          description: the period's clock hours
          default: []
        default:
          night: [0, 1, 2, 3, 4, 5, 6]
          morning: [7, 8, 9]
          midday: [10, 11, 12, 13]
          afternoon: [14, 15, 16, 17]
          evening: [18, 19, 20, 21, 22, 23]
      population:
        description: Where the population of each period comes from.
        type: object
        additionalProperties: false
        default: {}
        properties:
          source:
            description: "model: the residents moved by the hourly location shares (keys under model); rasters: one population GeoTIFF per period (key rasters)."
            type: string
            enum: [model, rasters]
            default: model
          rasters:
            description: "source rasters: one GeoTIFF (persons per pixel) per period, all on one grid (CRS, transform, size), each regridded to the analysis grid conserving its in-extent total."
            type: object
            propertyNames: {pattern: "^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$"}
            additionalProperties: {type: string, description: path of the period's population GeoTIFF, default: ""}
            default: {}
          model:
            description: "source model (docs/model.md §14): at each clock hour a group's share of the residents' total is placed on its layer; the shares of an hour sum to 1, so the total is the residents' at every hour."
            type: object
            additionalProperties: false
            default: {}
            properties:
              location_shares:
                description: "CSV with a column hour (0-23, once each) and the location columns the groups sum (default: the NHAPS hourly location shares as the SEEDPOD tool ships them, US 1992-94; no Dutch hourly table is open)."
                type: string
                default: resources/delft/daytime/nhaps_hourly_location_fractions.csv
              areas_path:
                description: "Census of areas (GeoJSON/GeoPackage in scenario.crs or with its CRS) holding the activity columns that the groups' layers name (default: CBS 2024 wijken, establishments per sector)."
                type: string
                default: resources/delft/daytime/cbs_wijk_2024_delft_region.geojson
              residential_landuse_path:
                description: "Polygons of residential land use (default: OpenStreetMap landuse=residential around Delft); an activity layer is the built-up land (census.landcover_path's built-up class) outside them."
                type: string
                default: resources/delft/daytime/osm_landuse_residential_delft_box.gpkg
              built_up_class:
                description: The land-cover class of built-up land (ESA WorldCover 50) in census.landcover_path, on which the activity layers lie.
                type: integer
                default: 50
              groups:
                description: "Location groups: the table columns each sums and the layer it is placed on (residents: where people live; else a column of areas_path, spread over each area's non-residential built-up land). Defaults: home on the residents; work (offices, factories, other indoor) on all establishments; education (schools, public buildings) on the public-sector/education/care establishments; shops (stores, bars, restaurants) on the trade-and-hospitality establishments; people in transit or outdoors stay with the residents (a stated assumption: they are near where they live and counted once)."
                type: object
                minProperties: 1
                propertyNames: {pattern: "^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$"}
                additionalProperties:
                  type: object
                  additionalProperties: false
                  required: [columns, place]
                  description: one location group
                  default: {}
                  properties:
                    columns:
                      type: array
                      minItems: 1
                      items: {type: string, description: a column of location_shares, default: residence_indoors}
                      description: columns of location_shares that the group sums
                      default: []
                    place:
                      type: string
                      description: "residents, or a column of areas_path"
                      default: residents
                default:
                  home: {columns: [residence_indoors, residence_outdoors], place: residents}
                  work: {columns: [office_factory, other_indoor], place: aantal_bedrijfsvestigingen}
                  education: {columns: [school_public_bldg], place: aantal_bedrijven_overheid_onderwijs_en_zorg}
                  shops: {columns: [mall_store, bar_restaurant], place: aantal_bedrijven_handel_en_horeca}
                  transit: {columns: [inside_vehicle, near_vehicle, other_outdoor], place: residents}
  experiment:
    description: "A sweep of your own (a config/experiments/*.yaml file sets it): its variants are every combination of the values in 'vary', each the He scenario at demand.he.volume_sweep_ratio and the base volume with those parameters. Results go to results/<scenario>/<name>/<variant>/, one directory per variant named by its parameters (Paramspace, e.g. shelter~0.8_failure_rate_per_h~3.42e-05). Target: snakemake experiment. Empty name: no experiment."
    type: object
    additionalProperties: false
    default: {}
    properties:
      name:
        description: "Experiment name: the results directory under results/<scenario>/. Letters, digits, '-' and '_'; not inputs, figures, blom2021 or he2022."
        type: string
        pattern: "^([A-Za-z0-9][A-Za-z0-9_-]{0,63})?$"
        default: ""
      description:
        description: What the experiment asks (shown in its summary figure and the report).
        type: string
        default: ""
      study:
        description: "The simulation each variant repeats: he2022 (He's OD paths at demand.he.volume_sweep_ratio, winds drawn per run, volume demand.he.packages_per_person_per_year)."
        type: string
        enum: [he2022]
        default: he2022
      vary:
        description: "Parameters to vary, 'model.<key>' or 'wind.shear_exponent', each with a list of values. Variants of model.failure_rate_per_h, fatality_a_j, fatality_b and shelter (a number) alone reuse the stored crash runs of the base He simulation (no descent is repeated); any other parameter re-simulates the variant's descents."
        type: object
        default: {}
        additionalProperties:
          description: values of one parameter
          type: array
          minItems: 1
          items: {type: number, description: one value of the sweep, default: 0}
          default: []
