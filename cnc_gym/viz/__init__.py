"""Layer 5, figures: the model's and the benchmark's plots (``figures`` gathers them; matplotlib
optional, the ``plot`` extra).

Imports the shop and the layers below it.
"""
