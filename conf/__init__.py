"""Hydra configuration tree of wbtm, shipped inside the package as ``wbtm.conf``."""
