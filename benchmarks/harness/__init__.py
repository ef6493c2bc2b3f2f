"""The harness: suites and their TOML files, one episode and its record, the run folder,
local and Ray pools, resumable bench sessions, batched policies and replays."""
