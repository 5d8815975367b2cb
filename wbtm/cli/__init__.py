"""Thin Hydra entry points: compose the config, convert it to spec dataclasses, call one
function of the package. No algorithm lives here."""
