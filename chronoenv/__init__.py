"""Recorded and synthetic long-term worlds of service robots as Gymnasium environments."""

# Registers the Gymnasium ids ("chronoenv/TopoNav-v0", ...); loads no env module.
import chronoenv.envs  # noqa: F401
