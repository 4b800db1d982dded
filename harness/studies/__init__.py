"""Batch studies: sweeps, their executors and case runners, the runs table, the gains report."""
