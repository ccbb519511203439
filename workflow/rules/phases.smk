# Stage 'phases': full traces of the selected controller, behavioural phases
# (sections 6.1-6.2), heading oscillation, activations by role and phase,
# and symmetry breaking of the hidden states.
PHASES_CFG = config["phases"]
# Both jobs hold every step of every trace: about 1.5 MB a trial.
TRACES_MEM_MB = max(2000, int(PHASES_CFG["trials"] * 1.5))


rule traces:
    input:
        selection=f"{DATA}/selection.nc",
    output:
        f"{DATA}/traces.nc",
    log:
        f"{LOGS}/traces.log",
    benchmark:
        f"{BENCH}/traces.tsv"
    params:
        **COMMON,
        settings=settings(phases=PHASES_CFG),
    threads: 1
    conda:
        conda_env
    resources:
        runtime=job_runtime_minutes("traces", config),
        mem_mb=TRACES_MEM_MB,
    shell:
        "{params.sbotlab} traces --selection {input.selection} --out {output} "
        "--workflow-config {params.config_json} > {log} 2>&1"


rule phases:
    input:
        f"{DATA}/traces.nc",
    output:
        f"{DATA}/phases.nc",
    log:
        f"{LOGS}/phases.log",
    benchmark:
        f"{BENCH}/phases.tsv"
    params:
        **COMMON,
    threads: 1
    conda:
        conda_env
    resources:
        runtime=10,
        mem_mb=TRACES_MEM_MB,
    shell:
        "{params.sbotlab} phases {input} --out {output} --workflow-config {params.config_json} > {log} 2>&1"


ALL_TARGETS.append(f"{DATA}/phases.nc")
