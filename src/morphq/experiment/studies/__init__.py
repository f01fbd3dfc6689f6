"""Studies and tuning: a configuration over many seeds and its aggregate (:mod:`.study`,
:mod:`.study_report`), the held-out analyses of docs/ (:mod:`.analysis`), and the Optuna tuning
of the nodes per level (:mod:`.tuning`, with the trial records, costs and checks in
:mod:`.trials`). Nothing is imported here."""
