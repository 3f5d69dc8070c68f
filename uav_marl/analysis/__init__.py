"""Reading run directories back: the figures (:mod:`~uav_marl.analysis.plotting`), the results
report with IQM and bootstrap CIs (:mod:`~uav_marl.analysis.report`), the multirun summary
(:mod:`~uav_marl.analysis.sweep_summary`) and time-to-score
(:mod:`~uav_marl.analysis.time_to_score`). Files in, tables and figures out: nothing here
trains or steps an env."""
