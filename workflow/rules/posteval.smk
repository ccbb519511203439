# Stage 'posteval' (section 6.2): the chosen controller on Theta_8 x
# trials_per_duplet with the binary criterion (a trial ends at a grip, at the
# first penalised collision or after 250 steps), Fig. 4 and heat maps over
# (alpha, beta); recorded trials for Fig. 3 and their animations.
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
        # ~0.3 ms per trial on one core, x2; 36,000 trials at the paper scale
        runtime=lambda wc: max(10, int(POSTEVAL["theta_n"] ** 2 * POSTEVAL["trials_per_duplet"] * 3e-4 / 60 * 2) + 5),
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


rule posteval_figure:
    input:
        f"{DATA}/posteval.nc",
    output:
        png=f"{FIGURES}/{{name}}.png",
        pdf=f"{FIGURES}/{{name}}.pdf",
    log:
        f"{LOGS}/posteval/{{name}}.log",
    benchmark:
        f"{BENCH}/posteval/{{name}}.tsv"
    params:
        **COMMON,
        figure=lambda wc: {"fig4_posteval": "fig4", "posteval_heatmaps": "posteval-heatmaps"}[wc.name],
    wildcard_constraints:
        name="fig4_posteval|posteval_heatmaps",
    threads: 1
    conda:
        conda_env
    resources:
        runtime=5,
        mem_mb=1500,
    shell:
        "{params.sbotlab} figure {params.figure} {input} --out {output.png} "
        "--workflow-config {params.config_json} > {log} 2>&1"


rule fig3:
    input:
        f"{DATA}/snapshots.nc",
    output:
        png=f"{FIGURES}/fig3_snapshots.png",
        pdf=f"{FIGURES}/fig3_snapshots.pdf",
    log:
        f"{LOGS}/posteval/fig3.log",
    benchmark:
        f"{BENCH}/posteval/fig3.tsv"
    params:
        **COMMON,
    threads: 1
    conda:
        conda_env
    resources:
        runtime=5,
        mem_mb=1500,
    shell:
        "{params.sbotlab} figure fig3 {input} --out {output.png} --workflow-config {params.config_json} > {log} 2>&1"


rule trial_gif:
    input:
        f"{DATA}/snapshots.nc",
    output:
        f"{FIGURES}/trial_{{example}}.gif",
    log:
        f"{LOGS}/posteval/trial_{{example}}.log",
    benchmark:
        f"{BENCH}/posteval/trial_{{example}}.tsv"
    params:
        **COMMON,
    wildcard_constraints:
        example="success|failure",
    threads: 1
    conda:
        conda_env
    resources:
        runtime=10,
        mem_mb=1500,
    shell:
        "{params.sbotlab} figure trial-gif-{wildcards.example} {input} --out {output} "
        "--workflow-config {params.config_json} > {log} 2>&1"


ALL_TARGETS += [
    f"{DATA}/posteval.nc",
    f"{DATA}/snapshots.nc",
    *expand(f"{FIGURES}/{{name}}.{{ext}}", name=["fig4_posteval", "posteval_heatmaps"], ext=["png", "pdf"]),
    *rules.fig3.output,
    *expand(f"{FIGURES}/trial_{{example}}.gif", example=["success", "failure"]),
]
