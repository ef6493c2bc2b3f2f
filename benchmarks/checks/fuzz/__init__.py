"""Fuzzing the inputs: the env's options and actions, the vector env, the files the CLI
reads; every case classed as refused clearly, accepted sanely or unclear."""
