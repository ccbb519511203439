# Stage 'posteval' (section 6.2): the chosen controller on Theta_8 x
# trials_per_duplet with the binary criterion (a trial ends at a grip, at the
# first penalised collision or after 250 steps), for Fig. 4 and the heat maps
# over (alpha, beta); recorded trials for Fig. 3 and their animations (the
# figures: workflow/rules/figures.smk).
POSTEVAL = config["posteval"]


rule posteval:
    input:
        selection=f"{DATA}/selection.nc",
    output:
        f"{DATA}/posteval.nc",
    log:
        f"{LOGS}/posteval/posteval.log",
    benchmark:
        f"{BENCH}/posteval/posteval.tsv"
    params:
        **COMMON,
        settings=settings(posteval=POSTEVAL),
    threads: 1
    conda:
        conda_env
    resources:
        runtime=job_runtime_minutes("posteval", config),
        mem_mb=3000,
    shell:
        "{params.sbotlab} posteval --selection {input.selection} --out {output} "
        "--workflow-config {params.config_json} > {log} 2>&1"


rule snapshots:
    input:
        selection=f"{DATA}/selection.nc",
    output:
        f"{DATA}/snapshots.nc",
    log:
        f"{LOGS}/posteval/snapshots.log",
    benchmark:
        f"{BENCH}/posteval/snapshots.tsv"
    params:
        **COMMON,
        settings=settings(snapshots=config["snapshots"], posteval={"max_collisions": POSTEVAL["max_collisions"]}),
    threads: 1
    conda:
        conda_env
    resources:
        runtime=10,
        mem_mb=2000,
    shell:
        "{params.sbotlab} snapshots --selection {input.selection} --out {output} "
        "--workflow-config {params.config_json} > {log} 2>&1"


ALL_TARGETS += [f"{DATA}/posteval.nc", f"{DATA}/snapshots.nc"]
