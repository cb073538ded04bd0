"""Rule functions: one per Snakemake rule, with the rule's name, in the module of its rule file.

A rule ``X`` in ``workflow/rules/<stage>.smk`` runs ``scripts/X.py``, which does nothing but
``run(uastpr.stages.<stage>.X, snakemake)``.  Every rule function has the signature

    X(inputs, outputs, *, <the rule's params>, <the wildcards it names>, [threads])

``inputs`` and ``outputs`` map the rule's file names (``input:`` / ``output:`` keywords) to
paths, so a test calls the same function the workflow runs, without Snakemake.  The
functions hold the orchestration (read, call the library, write atomically); the model and
its estimators live in the library modules they call.
"""

from __future__ import annotations

import inspect
from pathlib import Path


def run(fn, smk):
    """Call rule function ``fn`` with a rule's ``snakemake`` object (from ``scripts/<rule>.py``).

    Sends logging to the rule's log, passes the rule's ``params`` as keywords, plus the
    wildcards (and ``threads``) that ``fn`` names as parameters; a param wins over a wildcard
    of the same name (``scenario`` is both the wildcard and a section of the config).  Before
    ``fn`` runs, every chunk store among the inputs is checked against the rule's ``store_cfg``
    param (:func:`check_input_stores`); the stores ``fn`` writes record the rule's ``cfg``
    param, seed and kernel version (:func:`uastpr.risk.store.provenance`).
    """
    from ..io import script_logging
    from ..workdir import watch_snakemake

    script_logging(smk)
    watch_snakemake()  # the job stops when the snakemake that started it is killed
    names = inspect.signature(fn).parameters
    from ..names import from_param_text

    params = {k: from_param_text(v) for k, v in smk.params.items()}  # free text travels as param_text
    store_cfg = params.pop("store_cfg", None) if "store_cfg" not in names else params.get("store_cfg")
    check_input_stores(fn.__name__, dict(smk.input.items()), store_cfg)
    # the wildcards fn names (a param of the same name, such as the scenario section, wins)
    kwargs = {k: v for k, v in smk.wildcards.items() if k in names and k not in params}
    kwargs.update(params)
    if "threads" in names:
        kwargs["threads"] = smk.threads
    from ..io import reset_write_roots, set_write_roots
    from ..risk.store import reset_job_config, set_job_config
    from ..workdir import OUTPUT_FOLDERS

    token = set_job_config(params.get("cfg"))
    roots = set_write_roots(Path.cwd() / f for f in OUTPUT_FOLDERS)  # nothing written outside them
    try:
        result = fn(dict(smk.input.items()), dict(smk.output.items()), **kwargs)
    finally:
        reset_write_roots(roots)
        reset_job_config(token)
    if _is_job(smk):
        leave()
    return result


def _is_job(smk) -> bool:
    """``smk`` is the ``snakemake`` object of a Snakemake script job (not a test's stand-in)."""
    return type(smk).__name__ == "Snakemake" and type(smk).__module__.startswith("snakemake.")


def leave() -> None:
    """End a job's process now that its rule function has returned, without the interpreter's
    teardown: unloading Pandas, Numba, Zarr and the rest, and freeing the job's arrays object by
    object, took 0.3-0.8 s of every job (docs/performance.md).  Every output is
    written and closed by then (each through :func:`uastpr.io.atomic_path` or a library call that
    closes its file); the log handlers and the standard streams are flushed first.  A job that
    raises never gets here: it exits the normal way, with its traceback and a non-zero status;
    so does a job run under a profiler or a coverage tool (``sys.getprofile``, ``sys.gettrace``),
    which writes its data at exit."""
    import logging
    import os
    import sys

    if sys.getprofile() is not None or sys.gettrace() is not None:
        return
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(0)


def check_input_stores(rule: str, inputs: dict, store_cfg: dict | None) -> None:
    """Every chunk store among ``inputs`` (a path or a list of paths) must have been made with
    ``store_cfg`` (the producing rule's ``cfg`` param), its seed and this kernel version
    (:func:`uastpr.risk.store.check_provenance`); a rule that reads stores must say what it expects."""
    from ..risk.store import check_provenance, is_chunk_store

    for value in inputs.values():
        for path in value if isinstance(value, list) else [value]:
            if not isinstance(path, str) or not path.endswith(".zarr") or not is_chunk_store(path):
                continue
            if store_cfg is None:
                raise RuntimeError(f"rule {rule} reads the chunk store {path} but gives no store_cfg param (the "
                                   "config its producer was run with) to check it against")
            check_provenance(path, store_cfg)
