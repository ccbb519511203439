# Stage 'book': the Jupyter Book, the DAG's last stage.
#
# Every page of book/_toc.yml that is a MyST notebook (jupytext front matter)
# is executed by `book_notebook`, a wildcard rule: a notebook's inputs are the
# files its front matter lists under `sbotlab: datasets:` (in data/<scale>/)
# and `sbotlab: figures:` (in figures/<scale>/), so a changed dataset
# re-executes exactly the chapters that read it.  Adding a chapter needs no
# change here: drop book/<name>.md in, list it in book/_toc.yml.
# `book` then builds the HTML with execution off and warnings as errors, from
# book/ and the executed notebooks in book/_executed/<scale>/ (the defaults of
# `python -m sbotlab.cli.book build`).
from sbotlab.book import dag as book_dag  # imports no JAX, so DAG parsing stays fast

BOOK_SRC = "book"
# The pages: every chapter, or those on the stages after selection when the build analyses the reference
# controller (book/_toc_reference.yml).
BOOK_TOC = book_dag.TOC if CHOSEN == "evolved" else book_dag.REFERENCE_TOC
BOOK_PAGES = book_dag.chapters(BOOK_SRC, BOOK_TOC)  # {page: is_notebook}, in the table of contents' order
BOOK_EXECUTED = f"{BOOK_SRC}/_executed/{BUILD}"
BOOK_HTML = f"{BOOK_SRC}/_build/{BUILD}/html"
# The committed reference build's record, where there is one: every chapter that
# compares with the paper shows it beside this build's values.
REFERENCE_INPUT = [REFERENCE_RECORD] if Path(REFERENCE_RECORD).exists() else []


# The engine's speed, for the Performance chapter (not in the reference controller's book).
if CHOSEN == "evolved":

    rule book_engine_speed:
        output:
            f"{DATA}/engine_speed.json",
        log:
            f"{LOGS}/book/engine_speed.log",
        benchmark:
            f"{BENCH}/book/engine_speed.tsv"
        params:
            python=PYTHON,
            # the evolution's batch (100 genotypes x 40 trials); a small one at the test scale
            size="--genotypes 4 --trials 8 --repeats 1" if SCALE == "test" else "--genotypes 100 --trials 40 --repeats 5",
        threads: 1
        conda:
            conda_env
        resources:
            runtime=10,
            mem_mb=2000,
        shell:
            "{params.python} -m sbotlab.tools.bench --json {params.size} > {output}.tmp 2> {log} && mv {output}.tmp {output}"

    # The estimator's unit costs (the engine, a job of each kind, a chapter), measured once per build: the
    # Performance chapter projects every scale from them, and the tests compare them with this build's jobs.
    rule book_unit_costs:
        output:
            f"{DATA}/unit_costs.json",
        log:
            f"{LOGS}/book/unit_costs.log",
        benchmark:
            f"{BENCH}/book/unit_costs.tsv"
        params:
            python=PYTHON,
            # one run of each job sample at the test scale, whose projections are all fixed cost
            repeats="--job-repeats 1" if SCALE == "test" else "",
        threads: 1
        conda:
            conda_env
        resources:
            runtime=20,
            mem_mb=2000,
        shell:
            "{params.python} -m sbotlab estimate --measure-only {params.repeats} --json > {output}.tmp "
            "2> {log} && mv {output}.tmp {output}"


rule book_notebook:
    input:
        notebook=f"{BOOK_SRC}/{{chapter}}.md",
        data=lambda wc: book_dag.notebook_inputs(f"{BOOK_SRC}/{wc.chapter}.md", DATA, FIGURES, SWARM_N) + REFERENCE_INPUT,
    output:
        f"{BOOK_EXECUTED}/{{chapter}}.ipynb",
    log:
        f"{LOGS}/book/{{chapter}}.log",
    benchmark:
        f"{BENCH}/book/{{chapter}}.tsv"
    params:
        python=PYTHON,
        scale=BUILD,
    wildcard_constraints:
        chapter=r"[A-Za-z0-9][A-Za-z0-9_\-]*",
    threads: 1
    conda:
        conda_env
    resources:
        runtime=30,
        mem_mb=4000,
    shell:
        "{params.python} -m sbotlab.cli.book execute {input.notebook} {output} --scale {params.scale} > {log} 2>&1"


rule book:
    input:
        config=f"{BOOK_SRC}/_config.yml",
        toc=f"{BOOK_SRC}/{BOOK_TOC}",
        notebooks=[f"{BOOK_EXECUTED}/{page}.ipynb" for page, notebook in BOOK_PAGES.items() if notebook],
        pages=[f"{BOOK_SRC}/{page}.md" for page, notebook in BOOK_PAGES.items() if not notebook],
        static=sorted(str(p) for p in Path(BOOK_SRC, "_static").glob("*") if p.is_file()),  # CSS, JS
    output:
        directory(BOOK_HTML),
    log:
        f"{LOGS}/book/build.log",
    benchmark:
        f"{BENCH}/book/build.tsv"
    params:
        python=PYTHON,
        scale=BUILD,
        toc=BOOK_TOC,
    threads: 1
    conda:
        conda_env
    resources:
        runtime=20,
        mem_mb=4000,
    shell:
        "{params.python} -m sbotlab.cli.book build --scale {params.scale} --toc {params.toc} --out {output} > {log} 2>&1"


ALL_TARGETS.append(BOOK_HTML)
