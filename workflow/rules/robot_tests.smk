# Stage 'robot_tests': Table 1 in simulation (section 6.1).  The real-robot
# test protocol (no time or collision limit, failure after 60 s out of camera
# range, grip attempts classed I1 / I2) on the selected controller, under the
# conditions and perception profiles of config robot_tests.
ROBOT_TESTS = config["robot_tests"]


rule robot_tests:
    input:
        selection=f"{DATA}/selection.nc",
    output:
        f"{DATA}/robot_tests.nc",
    log:
        f"{LOGS}/robot_tests.log",
    benchmark:
        f"{BENCH}/robot_tests.tsv"
    params:
        **COMMON,
        settings=settings(robot_tests=ROBOT_TESTS),
    threads: 1
    conda:
        conda_env
    resources:
        # trials x time cap steps; about 0.5 s per 512 trials x 3,000 steps on one core, with a wide margin
        runtime=lambda wc: max(10, int((len(ROBOT_TESTS["conditions"]) + len(ROBOT_TESTS["sweep"]["strengths"]))
                                       * 36 * ROBOT_TESTS["trials_per_duplet"] * ROBOT_TESTS["time_cap"] / 2e7)),
        mem_mb=3000,
    shell:
        "{params.sbotlab} robot-tests --selection {input.selection} --out {output} "
        "--workflow-config {params.config_json} > {log} 2>&1"


rule robot_tests_figures:
    input:
        f"{DATA}/robot_tests.nc",
    output:
        attempts=f"{FIGURES}/robot_tests_attempts.png",
        attempts_pdf=f"{FIGURES}/robot_tests_attempts.pdf",
        sweep=f"{FIGURES}/robot_tests_sweep.png",
        sweep_pdf=f"{FIGURES}/robot_tests_sweep.pdf",
        gif_i1=f"{FIGURES}/robot_tests_recovery_I1.gif",
        gif_i2=f"{FIGURES}/robot_tests_recovery_I2.gif",
    log:
        f"{LOGS}/robot_tests_figures.log",
    benchmark:
        f"{BENCH}/robot_tests_figures.tsv"
    params:
        **COMMON,
    threads: 1
    conda:
        conda_env
    resources:
        runtime=10,
        mem_mb=1500,
    shell:
        "{params.sbotlab} robot-tests-figures {input} --attempts {output.attempts} --sweep {output.sweep} "
        "--gif-i1 {output.gif_i1} --gif-i2 {output.gif_i2} > {log} 2>&1"


ALL_TARGETS += rules.robot_tests_figures.output
