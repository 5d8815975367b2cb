"""wbtm: Watch-Bot, unsupervised learning of actions and their relations from RGB-D videos.

The package folders are the pipeline, in the order data flows: ``data`` (recordings in and out),
``sim`` (the activity simulator), ``features`` (clips, words, corpus), ``inference`` (sampler
kernels), ``models`` (specs, parameters, estimators, checkpoints), ``detection`` (Algorithm 1:
forgotten actions and their objects), ``eval`` (mapping, metrics, protocol), ``runtime``
(devices, pointing, watching) and ``cli`` (Hydra apps).
Nothing is imported eagerly: ``import wbtm`` is cheap.
"""

__version__ = "0.1.0"
__all__ = ["__version__"]
