# Stage 'noise': the noise sweep of Fig. 5 on the selected controller
# (section 6.2): mean fitness against a factor on all noise terms, for
# asymmetric, symmetric and symmetric + 1 degree starts.
NOISE = config["noise"]


rule noise_sweep:
    input:
        selection=f"{DATA}/selection.nc",
    output:
        f"{DATA}/noise_sweep.nc",
    log:
        f"{LOGS}/noise_sweep.log",
    benchmark:
        f"{BENCH}/noise_sweep.tsv"
    params:
        **COMMON,
        settings=settings(noise=NOISE),
    threads: 1
    conda:
        conda_env
    resources:
        runtime=job_runtime_minutes("noise_sweep", config),
        mem_mb=3000,
    shell:
        "{params.sbotlab} noise-sweep --selection {input.selection} --out {output} "
        "--workflow-config {params.config_json} > {log} 2>&1"


ALL_TARGETS.append(f"{DATA}/noise_sweep.nc")


rule noise_breakdown:
    input:
        selection=f"{DATA}/selection.nc",
    output:
        f"{DATA}/noise_breakdown.nc",
    log:
        f"{LOGS}/noise_breakdown.log",
    benchmark:
        f"{BENCH}/noise_breakdown.tsv"
    params:
        **COMMON,
        settings=settings(noise=NOISE),
    threads: 1
    conda:
        conda_env
    resources:
        runtime=job_runtime_minutes("noise_breakdown", config),
        mem_mb=3000,
    shell:
        "{params.sbotlab} noise-breakdown --selection {input.selection} --out {output} "
        "--workflow-config {params.config_json} > {log} 2>&1"


ALL_TARGETS.append(f"{DATA}/noise_breakdown.nc")
