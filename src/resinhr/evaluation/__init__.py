"""Evaluation of resinhr: the six configurations, metrics, statistics, figures and the user-study kit."""
