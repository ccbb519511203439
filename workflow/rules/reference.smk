# Stage 'reference' (chosen: reference): the committed reference build's
# controller stands in for this build's selection, so the stages after
# selection analyse it with this scale's settings; evolution and selection do
# not run.  Its selection.nc holds that one controller (sbotlab reference).


rule reference_selection:
    input:
        REFERENCE_RECORD,
    output:
        f"{DATA}/selection.nc",
    log:
        f"{LOGS}/reference_selection.log",
    benchmark:
        f"{BENCH}/reference_selection.tsv"
    params:
        **COMMON,
    threads: 1
    conda:
        conda_env
    resources:
        runtime=10,
        mem_mb=2000,
    shell:
        "{params.sbotlab} reference selection {input} --out {output} "
        "--workflow-config {params.config_json} > {log} 2>&1"


ALL_TARGETS.append(f"{DATA}/selection.nc")
