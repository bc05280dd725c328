"""The pipeline: wires the stages and hands every result to one recorder.

scene -> render -> segment -> reconstruct -> seed -> optimize -> check; each function here calls
stage verbs in order and records their results; no maths lives here. Named runs (plan, replay,
generate, dataset, train, eval, demo) are thin modules over these functions.
"""
