"""Layer 5, figures: the model's and the benchmark's plots (``figures``, matplotlib optional).

Imports the shop and the layers below it.
"""
