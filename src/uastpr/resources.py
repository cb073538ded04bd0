"""Memory of the workflow's jobs: one model for the rules' ``mem_mb`` and the config check.

Each rule that holds grid-sized arrays is given ``base + per_mcell × M + per_chunk_flight ×
chunk + per_flight × N`` MB, doubled on a retry, with M the analysis-grid cells in millions,
chunk ``simulation.chunk_size_flights`` and N the Blom flights (``demand.blom.n_flights``, or
:data:`BLOM_FLIGHTS_BOUND` while it is derived from the census).  :func:`job_mem_mb` is that
model; :data:`RULE_MEMORY` holds its figures per rule.  Before any job,
:func:`check_memory` refuses a configuration whose largest job would need more memory than
:func:`mem_limit_mb` allows: this machine's physical memory (or its cgroup limit), unless the
environment variable :data:`MEM_LIMIT_ENV` gives a limit in MB (e.g. the nodes of a cluster,
which may have more than the host that submits the jobs).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import NamedTuple

#: Environment variable that sets the memory limit (MB) in place of this machine's memory.
MEM_LIMIT_ENV = "UASTPR_MEM_LIMIT_MB"

#: Blom flights assumed while ``demand.blom.n_flights`` is null (known only after the demand step).
BLOM_FLIGHTS_BOUND = 2_000_000


class MemoryModel(NamedTuple):
    """MB a job needs: a base, and per million grid cells, per flight of a chunk, per Blom flight."""

    base: float
    per_mcell: float = 0.0
    per_chunk_flight: float = 0.0
    per_flight: float = 0.0


#: A He path job (simulation or reuse of stored runs): the runs are taken
#: ``uastpr.stages.simulate.HE_BLOCK_RUNS`` at a time, so no term grows with the run count.
#: Measured peak RSS (``/usr/bin/time -v``) on the default real Delft grid (2.88 M cells),
#: ratio 1:1: simulation 691 / 719 / 828 MB at 5 / 50 / 500 runs/s (ratio 1:0 at 500 runs/s,
#: 47 M runs: 927 MB), reuse 722 / 797 MB at 50 / 500 runs/s, against 1,520 MB declared:
#: ~265 MB of imports, ≤ ~320 MB for a block of runs and ~150 MB per million cells (13 float64
#: grids of the estimators, the population, the store's copies).
_HE_PATH_JOB = MemoryModel(800, per_mcell=250)

#: The memory model of every rule that declares ``mem_mb`` (rules without one get Snakemake's default).
RULE_MEMORY: dict[str, MemoryModel] = {
    "generate_synthetic_census": MemoryModel(1000),
    "generate_synthetic_wind": MemoryModel(1000),
    "rasterize_census": MemoryModel(1000, per_mcell=250),
    "ingest_wind": MemoryModel(1000),
    "sample_blom_demand": MemoryModel(1000, per_mcell=100, per_flight=0.0005),
    "build_he_destinations": MemoryModel(1000, per_mcell=100),
    "plan_he_paths": MemoryModel(1000, per_mcell=300),
    "simulate_blom_chunk": MemoryModel(1000, per_mcell=300, per_chunk_flight=0.005),
    "simulate_he_ratio": _HE_PATH_JOB,
    "simulate_he_sensitivity": _HE_PATH_JOB,
    "reuse_he_runs": _HE_PATH_JOB,
    "reduce_blom": MemoryModel(2000, per_mcell=500, per_flight=0.001),
    "reduce_he_variant": MemoryModel(2000, per_mcell=500),
    "export_he_routes": MemoryModel(1000),
    "simulate_operation": _HE_PATH_JOB,
    "reduce_operation": MemoryModel(2000, per_mcell=500),
    "export_operation_routes": MemoryModel(1000),
    "reuse_experiment_runs": _HE_PATH_JOB,
    "simulate_experiment_variant": _HE_PATH_JOB,
    "reduce_experiment_variant": MemoryModel(2000, per_mcell=500),
    "descent_mode_statistics": MemoryModel(1000, per_mcell=100, per_flight=0.0005),
    "summarize_mitigations": MemoryModel(2000, per_mcell=300, per_flight=0.0005),
    # the five ratios' candidates (sparse) and the scored cells; the summary re-estimates older
    # stores' replicate grids (G + 4 grids).  Measured peak RSS on real Delft (2.88 M cells):
    # plan 990 MB with 5 candidates per OD pair, 1,540 MB with 10 (with the simulations and the
    # summary in the same process); simulation, reduction and summary alone 1,389 MB
    "plan_volume_aware": MemoryModel(1500, per_mcell=400),
    "simulate_volume_aware": _HE_PATH_JOB,
    "summarize_volume_aware": MemoryModel(1500, per_mcell=450),
    # the residents, the period layers and the activity layers on the grid, the dasymetric
    # method's 5 x 5 sub-cell area ids (int32) and one upsampled strip
    "population_by_period": MemoryModel(1000, per_mcell=450),
    # simulate_blom_chunk's, plus the period populations (cells x periods float64)
    "simulate_time_of_day_blom_chunk": MemoryModel(1000, per_mcell=350, per_chunk_flight=0.005),
    "summarize_time_of_day": MemoryModel(1500, per_mcell=300, per_flight=0.001),
    # a He path job's, plus the period populations (cells x periods float64)
    "reuse_time_of_day_runs": MemoryModel(800, per_mcell=300),
    "summarize_time_of_day_paths": MemoryModel(1000),
}


def grid_cells(scenario: dict) -> int:
    """Cells of the analysis grid of ``scenario`` (its extent and cell size)."""
    x0, y0, x1, y1 = scenario["extent"]
    cell = scenario["cell_size_m"]
    return round((x1 - x0) / cell) * round((y1 - y0) / cell)


def blom_flights(cfg: dict) -> int:
    """The Blom flight count when explicit, else :data:`BLOM_FLIGHTS_BOUND`."""
    n = cfg["demand"]["blom"]["n_flights"]
    return BLOM_FLIGHTS_BOUND if n is None else int(n)


def job_mem_mb(rule: str, cfg: dict, attempt: int = 1) -> int:
    """MB given to a job of ``rule`` under the (validated) config ``cfg``, ``attempt`` times the model."""
    m = RULE_MEMORY[rule]
    size = (m.base + m.per_mcell * grid_cells(cfg["scenario"]) / 1e6
            + m.per_chunk_flight * cfg["simulation"]["chunk_size_flights"] + m.per_flight * blom_flights(cfg))
    return int(attempt * size)


def machine_mem_mb() -> int:
    """Physical memory of this machine (MB), or the memory limit of this process's cgroup if lower."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # not POSIX: read /proc/meminfo (kB)
        total = _meminfo_kb("MemTotal") * 1024
    for p in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = Path(p).read_text().strip()
        except OSError:
            continue
        if text.isdigit():
            total = min(total, int(text))
    return total // 2**20


def _meminfo_kb(field: str) -> int:
    for line in Path("/proc/meminfo").read_text().splitlines():
        name, _, value = line.partition(":")
        if name == field:
            return int(value.split()[0])
    raise OSError(f"/proc/meminfo has no {field}")


def mem_limit_mb() -> tuple[int, str]:
    """The memory (MB) a job may be given, and where that figure comes from."""
    env = os.environ.get(MEM_LIMIT_ENV, "").strip()
    if env:
        try:
            value = int(float(env))
        except ValueError:
            raise ValueError(f"environment variable {MEM_LIMIT_ENV}={env!r}: expected a number of MB") from None
        if value <= 0:
            raise ValueError(f"environment variable {MEM_LIMIT_ENV}={env!r}: expected a number of MB > 0")
        return value, f"{MEM_LIMIT_ENV}={env}"
    return machine_mem_mb(), "the memory of this machine"


def largest_job(cfg: dict) -> tuple[str, int]:
    """The rule whose job needs the most memory under ``cfg``, and its MB (first attempt)."""
    rules = [r for r in RULE_MEMORY if cfg["experiment"]["name"] or "experiment" not in r]
    rule = max(rules, key=lambda r: job_mem_mb(r, cfg))
    return rule, job_mem_mb(rule, cfg)


def check_memory(cfg: dict, limit_mb: int | None = None) -> list[str]:
    """Problems (config-key messages) when the largest job of ``cfg`` needs more than ``limit_mb``.

    ``limit_mb`` defaults to :func:`mem_limit_mb`.
    """
    if limit_mb is None:
        try:
            limit_mb, source = mem_limit_mb()
        except ValueError as exc:
            return [str(exc)]
    else:
        source = "the given limit"
    rule, need = largest_job(cfg)
    if need <= limit_mb:
        return []
    sc = cfg["scenario"]
    cells = grid_cells(sc)
    m = RULE_MEMORY[rule]
    chunk = cfg["simulation"]["chunk_size_flights"]
    model = (f"{m.base:g} MB + {m.per_mcell:g} MB per million cells"
             + (f" + {m.per_flight:g} MB per Blom flight" if m.per_flight else "")
             + (f" + {m.per_chunk_flight:g} MB per flight of a chunk" if m.per_chunk_flight else ""))
    grid = (f"{sc['cell_size_m']:g} m cells over scenario.extent {sc['extent']} make an analysis grid of "
            f"{cells:,} cells")
    parts = {  # the term that dominates names the key to change
        "grid": m.per_mcell * cells / 1e6,
        "flights": m.per_flight * blom_flights(cfg),
        "chunk": m.per_chunk_flight * chunk,
    }
    cause = max(parts, key=parts.get)
    head, fix = {
        "grid": (f"config key 'scenario.cell_size_m': {grid}", "use larger cells or a smaller extent"),
        "flights": (f"config key 'demand.blom.n_flights': {blom_flights(cfg):,} flights ({grid})",
                    "use fewer flights"),
        "chunk": (f"config key 'simulation.chunk_size_flights': {chunk:,} flights per chunk ({grid})",
                  "use smaller chunks"),
    }[cause]
    return [f"{head}; its largest job ({rule}: {model}) needs {need / 1024:,.1f} GiB, but {limit_mb / 1024:,.1f} GiB "
            f"are available ({source}); {fix}, or set {MEM_LIMIT_ENV} (MB) where the jobs run on machines with "
            "more memory"]
