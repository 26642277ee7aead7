"""A pybullet simulation of the acquisition protocol: a log pile cleared one log at a time, recorded by a
static, noisy RGB-D camera, with the truth (instance masks, poses, which log is free) kept alongside."""
