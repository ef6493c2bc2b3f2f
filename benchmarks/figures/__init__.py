"""The report's figures and tables regenerated from this project's envs (one module per
figure, their shared helpers) and the vision benchmark's figures."""
