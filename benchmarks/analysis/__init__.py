"""A run's report (summary tables and plots) and the statistics behind it: Wilson and
bootstrap intervals, paired tests, seed groups, summaries read back from their CSV."""
