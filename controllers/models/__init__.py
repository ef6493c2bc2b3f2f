"""Learned models as files: the safe format (JSON and safetensors), the shipped models
(``sb3/``, ``jacobian/``) by name, and the check that a model runs on the env it learned."""
