"""Training: the loops of the order and trajectory models (``loop``) and their data-parallel
run under torchrun (``distributed``)."""
