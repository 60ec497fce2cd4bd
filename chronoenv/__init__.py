"""Recorded and synthetic long-term worlds of service robots as Gymnasium environments."""
