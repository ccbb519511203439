# Stage 'selection' (section 6): the best genotype of every `stride`-th
# generation from `first_generation` on, of the runs that reached F = 100
# (fallback: the run(s) with the highest best fitness), each evaluated on
# Theta_8 x trials_per_duplet; the best mean fitness is the chosen controller.
# method: racing drops clearly worse members after slices of the trial set.
# The pool is split into `chunks` parallel jobs, merged by select_merge.
SEL = config["selection"]
from sbotlab.settings.config import workflow_config
from sbotlab.tools.estimate import chunk_runtime_minutes, default_pooled_runs

SELECTION_CHUNKS = [f"{DATA}/selection/chunk{k}.nc" for k in range(SEL["chunks"])]


rule select_chunk:
    input:
        evolution=f"{DATA}/evolution.nc",
    output:
        f"{DATA}/selection/chunk{{k}}.nc",
    log:
        f"{LOGS}/selection/chunk{{k}}.log",
    benchmark:
        f"{BENCH}/selection/chunk{{k}}.tsv"
    params:
        **COMMON,
        settings=settings(selection=SEL),
    wildcard_constraints:
        k=r"\d+",
    threads: 1
    conda:
        conda_env
    resources:
        runtime=lambda wc: chunk_runtime_minutes(config),
        mem_mb=2000,
    shell:
        "{params.sbotlab} select-chunk --evolution {input.evolution} --out {output} --chunk {wildcards.k} "
        "--workflow-config {params.config_json} > {log} 2>&1"


rule select_merge:
    input:
        evolution=f"{DATA}/evolution.nc",
        chunks=SELECTION_CHUNKS,
    output:
        f"{DATA}/selection.nc",
    log:
        f"{LOGS}/selection/merge.log",
    benchmark:
        f"{BENCH}/selection/merge.tsv"
    params:
        **COMMON,
    threads: 1
    conda:
        conda_env
    resources:
        runtime=10,
        mem_mb=2000,
    shell:
        "{params.sbotlab} select-merge --evolution {input.evolution} --out {output} "
        "--workflow-config {params.config_json} {input.chunks} > {log} 2>&1"


ALL_TARGETS.append(f"{DATA}/selection.nc")


# The estimate's sample of racing (sbotlab estimate, book/performance.md): one
# chunk of this pool raced at another scale's selection settings (race_sample.of:
# the paper's at the quick and paper scales), a chunk of that scale's size, so
# that the projected selection time rests on racing as that scale runs it.
_RACED = workflow_config(overrides={"scale": config["race_sample"]["of"]})


rule race_sample:
    input:
        evolution=f"{DATA}/evolution.nc",
    output:
        f"{DATA}/race_sample.nc",
    log:
        f"{LOGS}/selection/race_sample.log",
    benchmark:
        f"{BENCH}/selection/race_sample.tsv"
    params:
        **COMMON,
        settings=settings(race_sample=config["race_sample"], first_generation=SEL["first_generation"],
                          raced=_RACED["selection"]),
    threads: 1
    conda:
        conda_env
    resources:
        runtime=chunk_runtime_minutes(_RACED, pooled_runs=default_pooled_runs(_RACED)),
        mem_mb=2000,
    shell:
        "{params.sbotlab} race-sample --evolution {input.evolution} --out {output} "
        "--workflow-config {params.config_json} > {log} 2>&1"


ALL_TARGETS.append(f"{DATA}/race_sample.nc")
