# sbotlab: reproduce "Evolving Self-Assembly in Autonomous Homogeneous Robots".
#   snakemake --cores 2                     # quick scale (default)
#   snakemake --cores 2 --config scale=paper
# Stages live in workflow/rules/*.smk, one file per stage; each appends its
# final targets to ALL_TARGETS.  workflow/rules/common.smk resolves and checks
# the config before any job starts.
configfile: "config/config.yaml"


envvars:
    "PATH",


include: "workflow/rules/common.smk"


onstart:
    record_owner()  # this run now holds the lock: note who, so a rerun can tell a stale lock
    write_workflow_config()


rule workflow_config:
    output:
        CONFIG_JSON,
    log:
        f"{LOGS}/workflow_config.log",
    params:
        text=CONFIG_TEXT,
    localrule: True
    run:
        write_workflow_config()


ALL_TARGETS = []


if CHOSEN == "evolved":

    include: "workflow/rules/evolution.smk"
    include: "workflow/rules/selection.smk"

else:  # the reference build's controller, read from its record: no evolution, no selection

    include: "workflow/rules/reference.smk"


include: "workflow/rules/posteval.smk"
include: "workflow/rules/noise.smk"
include: "workflow/rules/phases.smk"
include: "workflow/rules/robot_tests.smk"
include: "workflow/rules/scalability.smk"
include: "workflow/rules/findings.smk"
if CHOSEN == "evolved":  # the variants re-run evolution

    include: "workflow/rules/variants.smk"


include: "workflow/rules/figures.smk"
if CHOSEN == "evolved":  # the N-robot study evolves its own controllers (none unless swarm_evolution.n_robots)

    include: "workflow/rules/swarm.smk"


include: "workflow/rules/book.smk"


rule all:
    default_target: True
    input:
        ALL_TARGETS,
        every_named_file(),


# Every dataset and no figure or book: on a cluster, the compute-heavy part
# (snakemake --profile profiles/slurm datasets); the figures and the book can
# then be made anywhere the data folder is.
rule datasets:
    input:
        [f for f in [*ALL_TARGETS, *every_named_file()] if f.startswith(f"{DATA}/")],
    localrule: True
