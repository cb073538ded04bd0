# The jobs' resources (cluster runs): every rule's mem_mb and runtime, included by common.smk
# before the rule files that use them.

def mem_mb(rule):
    """mem_mb for `resources:`, from the memory model of uastpr.resources (the same model the
    validation uses to refuse a grid that cannot fit), times the attempt on a retry."""

    def mem(wildcards, attempt):
        return job_mem_mb(rule, config, attempt)

    return mem


def runtime_min(base, per_chunk_flight=0.0):
    """runtime (minutes) for `resources:`, doubled on a retry."""

    def runtime(wildcards, attempt):
        return int(attempt * (base + per_chunk_flight * config["simulation"]["chunk_size_flights"]))

    return runtime

