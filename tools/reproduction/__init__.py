"""Helpers of tools/reproduction_report.py: the formulas its explanations compute
(:mod:`.formulas`) and the parser of the study's reported results (:mod:`.study_results`)."""
