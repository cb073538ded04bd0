# Constants and input functions of risk by time of day (time_of_day.smk), included by common.smk: they share
# its names (config, SCENARIO, the path constants, cfg_keys, he_variant_files ...).

from uastpr.stages.keys import POPULATION_KEYS as TOD_POPULATION_KEYS

TOD_DIR = result("time_of_day")
TOD_FLIGHTS = f"{TOD_DIR}/blom2021/demand/flights.parquet"  # the Blom flights at their clock hours
#: A time-of-day chunk reads the Blom chunk's keys and the time of day's (its store records both).
TOD_SIM_KEYS = (*BLOM_SIM_KEYS, "time_of_day", "demand.hourly_profile")


def time_of_day_population_input(wildcards):
    """The files population_by_period reads: one raster per period (``raster_<period>``), or the
    model's location shares, areas, residential land use and the census land cover."""
    pop = config["time_of_day"]["population"]
    if pop["source"] == "rasters":
        return {f"raster_{p}": repo_path(f) for p, f in pop["rasters"].items()}
    m = pop["model"]
    files = {"location_shares": repo_path(m["location_shares"]), "areas": repo_path(m["areas_path"]),
             "residential_landuse": repo_path(m["residential_landuse_path"])}
    if config["census"]["landcover_path"]:
        files["landcover"] = repo_path(config["census"]["landcover_path"])
    return files


def time_of_day_chunk_stores(wildcards):
    return blom_chunk_stores(wildcards, f"{TOD_DIR}/blom2021/sim/chunk_{{chunk}}.zarr")


#: A time-of-day reuse of a path simulation's runs reads He's simulation keys and the time of day's.
TOD_PATH_KEYS = (*HE_SIM_KEYS, "time_of_day", "demand.hourly_profile")


def time_of_day_he_files(name):
    """One time-of-day file per configured ratio, in config order (an input function)."""

    def files(wildcards):
        return [f"{TOD_DIR.format(scenario=wildcards.scenario)}/he2022/risk_ratio~{ratio_tag(r)}/{name}"
                for r in config["plan"]["ratios"]]

    return files


def time_of_day_targets():
    """Blom's per-period table, figure and summary, He's ratios per period, and the operator's
    routes per period when operation.routes.path is set."""
    names = ["by_period.csv", "residents_above_contours.csv", "summary.json", "cgr_by_hour.png"]
    files = [f"{TOD_DIR}/blom2021/{n}" for n in names] + [f"{TOD_DIR}/he2022/by_period.csv"]
    if config["operation"]["routes"]["path"] is not None:
        files.append(f"{TOD_DIR}/operation/by_period.csv")
    return expand(files, scenario=SCENARIO)

