"""Pieces every policy of the plugin shares: config base, backbones, history processors and queue."""
