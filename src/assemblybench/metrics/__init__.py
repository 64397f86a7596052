"""Metrics of the paper: ordering (KD), final pose (SCD, PA, SR), simulated (ACD, FCD, PA, SR).

Every metric is computed in normalised units (``units``); chamfer distances
follow Manual-PA (``chamfer``). ``evaluation`` assembles them into the long
METRICS table.
"""
