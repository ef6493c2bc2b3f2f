"""Everything that runs episodes and reads their records, by concern: ``harness`` (suites,
episodes, run folders, pools), ``analysis`` (reports and statistics), ``figures`` (the
report's figures), ``checks`` (throughput, fuzz, soak, design checks), ``media`` (the
demo and videos), ``learning`` (datasets and RL budget runs) and ``servo`` (a
controller on a real or simulated arm through the hardware boundary)."""
