"""``pkm-gym view``: the command's work once its arguments are parsed (``pkm_gym.cli.view``
defines them)."""

from __future__ import annotations

import argparse

from pkm_gym.extras import require_extra


def run_view(args: argparse.Namespace) -> int:
    """Serve the viewer of a live episode (``--env``, ``--controller``, ``--seed``) or of
    a logged one (``--replay FILE``) until Ctrl-C; 0 once stopped."""
    require_extra("view", "pkm-gym view")
    if args.rerun is not None:
        require_extra("rerun", "pkm-gym view --rerun")
        if args.rerun.suffix != ".rrd":
            raise ValueError(f"--rerun must name a .rrd file, got {args.rerun}")
        if args.rerun.exists() and not args.force:
            raise ValueError(f"--rerun {args.rerun} exists: give a new file, or --force")
        args.rerun.parent.mkdir(parents=True, exist_ok=True)
    from pkm_gym.benchmarks.harness.episode import trusted
    from pkm_gym.files.nesting import loads_json
    from pkm_gym.viewer.app import serve
    from pkm_gym.viewer.logged import LoggedEpisode, replayable
    from pkm_gym.viewer.session import Choice, EpisodeSession

    records = None
    if args.replay is not None:
        records = replayable(args.replay)
        source = LoggedEpisode(records[0])
    else:
        kwargs = loads_json(args.env_kwargs, "--env-kwargs") if args.env_kwargs else {}
        spec = trusted(args.controller) if args.trust_model else args.controller
        source = EpisodeSession(Choice(args.env, kwargs, spec, args.seed))
    serve(source, args.host, args.port, records, args.out, args.rerun)
    return 0
