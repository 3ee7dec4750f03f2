"""Experiments: the paper's scenario x condition matrix, in-process, in parallel, with plots."""
