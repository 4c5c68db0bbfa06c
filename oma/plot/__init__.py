"""Figures from result objects (matplotlib ``Figure`` objects; no pyplot state is changed).

comparison       time and spectrum overlays, residual spectrogram and map of a Comparison
diagnosis        ranking of the effects tried and the error history
damping          fitted free decays over the measured ones
stabilization    stabilisation diagram with the selected modes
modes, spectra   mode shapes, MAC, singular values and ANPSD
simulation       a simulated passage and its contact forces
sweep            maximum deck response against speed
monitor          tracked frequencies against time and temperature, novelty and alarms
"""
