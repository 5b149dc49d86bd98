"""Evaluation: classifiers and the scene pipeline scored against labelled data, and training sweeps
compared. `labels` reads manifests, `metrics` computes the published figures, `harness` runs an
evaluation, `comparison` compares a sweep's runs, `report` writes the tables and figures.
"""
