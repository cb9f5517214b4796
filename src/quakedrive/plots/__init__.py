"""Matplotlib figures (Agg backend), one function per figure of the paper."""
