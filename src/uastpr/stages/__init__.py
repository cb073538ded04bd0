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


def run(fn, smk):
    """Call rule function ``fn`` with a rule's ``snakemake`` object (from ``scripts/<rule>.py``).

    Sends logging to the rule's log, passes the rule's ``params`` as keywords, plus the
    wildcards (and ``threads``) that ``fn`` names as parameters; a param wins over a wildcard
    of the same name (``scenario`` is both the wildcard and a section of the config).
    """
    from ..io import script_logging

    script_logging(smk)
    names = inspect.signature(fn).parameters
    params = dict(smk.params.items())
    # the wildcards fn names (a param of the same name, such as the scenario section, wins)
    kwargs = {k: v for k, v in smk.wildcards.items() if k in names and k not in params}
    kwargs.update(params)
    if "threads" in names:
        kwargs["threads"] = smk.threads
    return fn(dict(smk.input.items()), dict(smk.output.items()), **kwargs)
