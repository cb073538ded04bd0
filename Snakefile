# uastpr: third-party ground risk of a UAS parcel-delivery service (Blom et al. 2021,
# He et al. 2022).  Run `snakemake --cores 2`; see README.md.
import sys
from pathlib import Path

from snakemake.utils import min_version

min_version("9.0")
sys.path.insert(0, str(Path(workflow.basedir) / "src"))

from uastpr.config import check_config_files

# The default config, found from the Snakefile so that `-d/--directory` works; a
# `--configfile` on the command line is merged over it.  Its YAML is checked first, so
# that an error names the file and line (Snakemake's own message names neither).
check_config_files([Path(workflow.basedir) / "config" / "config.yaml"])


configfile: str(Path(workflow.basedir) / "config" / "config.yaml")


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/inputs.smk"
include: "workflow/rules/demand.smk"
include: "workflow/rules/plan.smk"
include: "workflow/rules/simulate.smk"
include: "workflow/rules/indicators.smk"
include: "workflow/rules/sora.smk"
include: "workflow/rules/experiment.smk"
include: "workflow/rules/operation.smk"
include: "workflow/rules/map.smk"
include: "workflow/rules/convergence.smk"
include: "workflow/rules/mitigations.smk"
include: "workflow/rules/volume_aware.smk"
include: "workflow/rules/time_of_day.smk"


rule all:
    input:
        inputs_targets(),
        blom2021_targets(),
        he2022_targets(),
        operation_targets(),
        SORA_TARGETS,
        map_targets(),
    default_target: True


rule blom2021:
    input:
        blom2021_targets(),


rule he2022:
    input:
        he2022_targets(),


# the operator's network: snakemake --cores 2 operation --configfile config/examples/delft-operator.yaml
rule operation:
    input:
        operation_required_targets,


# a user sweep: snakemake --cores 2 experiment --configfile config/experiments/<file>.yaml
rule experiment:
    input:
        experiment_targets(),


# the convergence study (not part of `all`): snakemake --cores 2 convergence
rule convergence:
    input:
        convergence_targets(),


# the mitigations study (not part of `all`): snakemake --cores 2 mitigations
rule mitigations:
    input:
        mitigations_targets(),


# volume-aware planning against the fixed ratios (not part of `all`): snakemake --cores 2 volume_aware
rule volume_aware:
    input:
        volume_aware_targets(),


# risk by time of day (not part of `all`): snakemake --cores 2 time_of_day
rule time_of_day:
    input:
        time_of_day_targets(),
