"""The ReSIn-HR ablation: six configurations, a corpus, per-turn measures, statistics, a report.

- ``corpus``: ``load_corpus()``, the packaged conversation turns (user prompt + the robot's reply);
- ``configs``: ``CONFIGURATIONS`` (PreDefined, Speech-Only, Text-Only, NoSync, NoEmotion, Full) as
  pipeline switches, ``get_configuration(name)``;
- ``harness``: ``perform`` one turn on the simulator into a turn folder, ``run`` the matrix with a
  resumable cache;
- ``metrics``: what is measured on a performed turn; ``stats``: bootstrap intervals and Wilcoxon
  tests; ``report``: results.csv / results.json, report.md / report.html with the figures;
- ``study``: the user-study kit (blinded clips, the rating form, Friedman / Wilcoxon, Table II).

``resinhr eval`` runs it from the command line.
"""
