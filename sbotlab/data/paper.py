"""Numbers reported in the paper, for side-by-side comparison in figures and the book.

Ampatzis, Tuci, Trianni, Christensen, Dorigo: "Evolving Self-Assembly in
Autonomous Homogeneous Robots: Experiments With Two Physical Robots".
The method's constants come first, as names the engine, the GA and the stages
import (each is defined here only); then the results the paper reports, each
entry as (value, where the paper states it).
"""

# ---------------------------------------------------------------- the method (sections 4-6)

POPULATION = 100  # section 4: "The population contains 100 genotypes"
N_PARENTS = 5  # section 4: "the five highest scoring individuals ... are chosen for reproduction"
COPIES = 20  # section 4: "twenty copies of each highest scoring individual"
MUTATION_RATE = 0.25  # section 4: a Gaussian offset on each gene "with a probability of 0.25"
MAX_STEPS = 250  # section 5: a trial lasts "50 simulated seconds (250 simulation cycles)"
MAX_COLLISIONS = 20  # section 5: "a trial is also terminated if the robots incur in 20 collisions"
EVOLUTION_THETA_N = 4  # section 5: trials start from the duplets of Theta_4 ...
EVOLUTION_TRIALS_PER_DUPLET = 4  # ... each duplet 4 times: 10 x 4 = 40 trials per genotype
SELECTION_THETA_N = 8  # section 6: the pool is re-evaluated on Theta_8 (36 duplets) ...
SELECTION_TRIALS_PER_DUPLET = 1_000  # ... 1,000 times each
POOL_FIRST_GENERATION = 5_000  # section 6: the best genotype of each generation from 5,000 on ...
POOL_SIZE = 20_000  # ... to 10,000, of the 4 runs that reached F = 100 (read as 4 runs x generations 5,000-9,999)
POSTEVAL_THETA_N = 8  # section 6.2: the chosen controller is post-evaluated on Theta_8 ...
POSTEVAL_TRIALS_PER_DUPLET = 1_000  # ... 1,000 times each duplet
NOISE_THETA_N = 8  # section 6.2: the noise tests draw their trials from Theta_8
ROBOT_TEST_THETA_N = 8  # section 6.1: the real-robot tests start from the 36 duplets of Theta_8

# ---------------------------------------------------------------- the results

EVOLUTION = {
    "runs": (20, "section 6: twenty randomly seeded evolutionary simulations"),
    "generations": (10_000, "section 6: run for 10,000 generations"),
    "runs_reaching_F100": (4, "section 6: the runs reaching F = 100 'are 4 out of 20'"),
    "population": (POPULATION, "section 4"),
    "trials_per_genotype": (10 * EVOLUTION_TRIALS_PER_DUPLET, "section 5: 10 duplets of Theta_4, 4 times each"),
}

SELECTION = {
    "pool_generations": ((POOL_FIRST_GENERATION, 10_000), "section 6: best genotype of each generation 5,000-10,000"),
    "trials": (36 * SELECTION_TRIALS_PER_DUPLET, "section 6: 36 duplets of Theta_8 x 1,000 trials"),
}

POSTEVAL = {
    "n_duplets": (36, "section 6, footnote 3: Theta_8"),
    "n_symmetric": (8, "Fig. 4 caption: 8 of 36 duplets symmetric"),
    "n_asymmetric": (28, "Fig. 4 caption: 28 of 36 duplets asymmetric"),
    "trials_per_duplet": (POSTEVAL_TRIALS_PER_DUPLET, "section 6.2"),
    "median_success_asymmetric": (0.95, "section 6.2: 'both medians are around 95%' (Fig. 4a)"),
    "median_success_symmetric": (0.95, "section 6.2: 'both medians are around 95%' (Fig. 4a)"),
    "role_ratio_symmetric": (0.50, "section 6.2: symmetric duplets 'around 50%' (Fig. 4b)"),
    "role_ratio_asymmetric": (1.00, "section 6.2: 'the large majority' of asymmetric duplets 'near 100%' (Fig. 4b)"),
}

NOISE = {
    "trials_per_level": (1_000, "section 6.2: 1,000 trials drawn from Theta_8 per condition"),
    "symmetric_threshold": (0.10, "section 6.2: the noise factor 'has to be over 10%' for symmetric trials"),
    "asymmetric_flat": (True, "section 6.2: asymmetric and symmetric+1 deg lines do not depend on noise"),
}

PHASES = {
    "ra_phase_share": (0.5, "section 6.1: 'in the great majority of the trials' the robots go through an RA-phase "
                            "(read here as more than half)"),
}

REAL_ROBOTS = {
    "successes": (135, "section 6.1: 135 out of 136 trials"),
    "trials": (136, "section 6.1"),
}

# Table 1 as printed: successful trials per gripping attempt, the inaccuracies
# (I1, I2, I3) of the failed attempts before them, and the failures.
# The percentages are the paper's; trials_per_test is Theta_8's 36 duplets.
TABLE1 = {
    "trials_per_test": 36,
    "rows": {
        "G25": {"1st": 28, "1st %": 77.78, "2nd": 7, "2nd %": 19.44, "2nd I1": 6, "2nd I2": 1, "2nd I3": 0,
                "3rd": 1, "3rd %": 2.78, "3rd I1": 2, "3rd I2": 0, "3rd I3": 0, "failures": 0, "failures %": 0.0},
        "G30": {"1st": 29, "1st %": 80.56, "2nd": 6, "2nd %": 16.67, "2nd I1": 3, "2nd I2": 3, "2nd I3": 0,
                "3rd": 1, "3rd %": 2.78, "3rd I1": 1, "3rd I2": 1, "3rd I3": 0, "failures": 0, "failures %": 0.0},
        "B30": {"1st": 26, "1st %": 72.22, "2nd": 5, "2nd %": 13.89, "2nd I1": 3, "2nd I2": 2, "2nd I3": 0,
                "3rd": 4, "3rd %": 11.11, "3rd I1": 8, "3rd I2": 0, "3rd I3": 0, "failures": 1, "failures %": 2.78},
        "R30": {"1st": 21, "1st %": 58.33, "2nd": 12, "2nd %": 33.33, "2nd I1": 8, "2nd I2": 0, "2nd I3": 2,
                "3rd": 4, "3rd %": 11.11, "3rd I1": 7, "3rd I2": 0, "3rd I3": 1, "failures": 0, "failures %": 0.0},
    },
    "source": "section 6.1, Table 1",
}


def table1_inconsistencies(table: dict = TABLE1) -> list[str]:
    """Where Table 1 disagrees with itself or with the text, computed from the printed numbers."""
    notes = []
    rows, n = table["rows"], table["trials_per_test"]
    total = sum(r["1st"] + r["2nd"] + r["3rd"] + r["failures"] for r in rows.values())
    successes = sum(r["1st"] + r["2nd"] + r["3rd"] for r in rows.values())
    text_k, text_n = REAL_ROBOTS["successes"][0], REAL_ROBOTS["trials"][0]
    if (successes, total) != (text_k, text_n):
        notes.append(f"the text reports {text_k} successes in {text_n} trials; the table's rows add up to "
                     f"{successes} successes in {total} trials ({len(rows)} tests × {n} duplets = {len(rows) * n})")
    for name, r in rows.items():
        k = r["1st"] + r["2nd"] + r["3rd"] + r["failures"]
        pct = r["1st %"] + r["2nd %"] + r["3rd %"] + r["failures %"]
        if k != n or abs(pct - 100.0) > 0.05:
            notes.append(f"the {name} row adds up to {k} trials and {pct:.1f} %, not {n} and 100 %")
        for attempt, failed_before in (("2nd", 1), ("3rd", 2)):
            inacc = r[f"{attempt} I1"] + r[f"{attempt} I2"] + r[f"{attempt} I3"]
            if inacc != failed_before * r[attempt]:
                notes.append(f"the {name} row's {r[attempt]} successes at the {attempt} attempt had "
                             f"{failed_before * r[attempt]} failed attempts before them, but list {inacc} inaccuracies")
    return notes


def value(table: dict, key: str):
    """The paper's value for ``key`` in ``table`` (without the citation)."""
    return table[key][0]
