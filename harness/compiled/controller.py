"""TEMPORARY stand-in until the compiled controller lands (numpy inside)."""
import numpy as np
from lbcs.control import evaluate

_P = {}

def pack(params, batch):
    return (params,)

def evaluate_into(state, wp, mask, params, sigma, lyap, mins):
    ev = evaluate(state, wp, mask, params)
    sigma[...] = ev.sigma; lyap[...] = ev.lyapunov; mins[...] = ev.min_avoidance
    return bool(ev.in_domain.all())
