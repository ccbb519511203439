"""Layer 5: what every stage reads trials with: trial sets, trial records and their summaries, roles,
behavioural phases, the role map's measures and statistics.  It imports no stage."""
