# Stage 1: the GA (sections 4-5).  One job per run; each resumes from its
# checkpoint if a previous job was killed.  The checkpoint outlives the job:
# a rerun of a finished run (its output deleted, or marked incomplete after
# Snakemake itself was killed) rewrites the output from it at once, and a
# larger `generations` extends the run from where it ended.  Its name carries
# a digest of the settings it depends on, so other settings start afresh.
# With `evolution.batch_runs: true` one job (evolve_runs) evolves all runs
# together, with the same checkpoints and bitwise the same run files.
EVO = config["evolution"]
RUN_SEEDS = list(range(1, EVO["runs"] + 1))


rule evolve:
    output:
        f"{DATA}/runs/run{{seed}}.nc",
    log:
        f"{LOGS}/evolve/run{{seed}}.log",
    benchmark:
        f"{BENCH}/evolve/run{{seed}}.tsv"
    params:
        **COMMON,
        settings=run_settings(EVO),
        checkpoint=f"{DATA}/checkpoints/run{{seed}}-{checkpoint_tag(EVO)}.nc",
    wildcard_constraints:
        seed=r"\d+",
    threads: 1
    conda:
        conda_env
    resources:
        runtime=job_runtime_minutes("evolve", config),
        mem_mb=2000,
    shell:
        "{params.sbotlab} evolve --seed {wildcards.seed} --out {output} --checkpoint {params.checkpoint} "
        "--no-progress --workflow-config {params.config_json} > {log} 2>&1"


if EVO["batch_runs"]:

    ruleorder: evolve_runs > evolve

    rule evolve_runs:
        output:
            expand(f"{DATA}/runs/run{{seed}}.nc", seed=RUN_SEEDS),
        log:
            f"{LOGS}/evolve/runs.log",
        benchmark:
            f"{BENCH}/evolve/runs.tsv"
        params:
            **COMMON,
            settings=run_settings(EVO),
            seeds=" ".join(map(str, RUN_SEEDS)),
            checkpoints=" ".join(f"{DATA}/checkpoints/run{s}-{checkpoint_tag(EVO)}.nc" for s in RUN_SEEDS),
        threads: 1
        conda:
            conda_env
        resources:
            **evolve_runs_resources(config),
        shell:
            EVOLVE_RUNS_SHELL


rule evolution_combined:
    input:
        expand(f"{DATA}/runs/run{{seed}}.nc", seed=RUN_SEEDS),
    output:
        f"{DATA}/evolution.nc",
    log:
        f"{LOGS}/evolution_combined.log",
    benchmark:
        f"{BENCH}/evolution_combined.tsv"
    params:
        **COMMON,
    threads: 1
    conda:
        conda_env
    resources:
        runtime=10,
        mem_mb=2000,
    shell:
        "{params.sbotlab} evolution-combine {input} --out {output} --workflow-config {params.config_json} > {log} 2>&1"
