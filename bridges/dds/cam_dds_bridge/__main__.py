"""python -m cam_dds_bridge --hub http://localhost:8080/hub --domain 0"""

import argparse
import asyncio
import logging
import os
import signal
import sys

from .bridge import Bridge
from cam_sim import CamClient
from .owner_token import read_owner_token, write_owner_token


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m cam_dds_bridge",
                                     description="Bridge the CAM hub (SignalR) and a DDS domain (Cyclone DDS).")
    parser.add_argument("--hub", default="http://localhost:8080/hub", help="CAM hub URL (default %(default)s)")
    parser.add_argument("--domain", type=int, default=0, help="DDS domain id, 0..232 (default %(default)s)")
    parser.add_argument("--owner-id", default=None, help="the bridge's owner id at the hub (default dds-bridge-<domain>)")
    parser.add_argument("--name", default=None, help="display name at the hub")
    parser.add_argument("--token", default=None,
                        help="bearer token (JWT) with the role bridge, e.g. from `npx cam token --role bridge`"
                             " (default: $CAM_TOKEN)")
    parser.add_argument("--owner-token", default=None,
                        help="the ownerToken the hub gave this owner id before, to come back as the same owner"
                             " after a restart (default: $CAM_OWNER_TOKEN)")
    parser.add_argument("--owner-token-file", default=None,
                        help="file holding the ownerToken: read at start if it exists, rewritten (mode 0600) with"
                             " the hub's newest one (default: $CAM_OWNER_TOKEN_FILE)")
    parser.add_argument("--state-reliability", choices=["best-effort", "reliable"], default="best-effort",
                        help="reliability of cam/AgentState writes (default %(default)s)")
    parser.add_argument("--stats-interval", type=float, default=0.0,
                        help="log counters every N seconds (0: never)")
    parser.add_argument("--log-level", default="INFO", choices=["DEBUG", "INFO", "WARNING", "ERROR"])
    args = parser.parse_args(argv)
    if not 0 <= args.domain <= 232:
        parser.error(f"--domain must be between 0 and 232, got {args.domain}")
    args.token = args.token or os.environ.get("CAM_TOKEN") or None
    args.owner_token = args.owner_token or os.environ.get("CAM_OWNER_TOKEN") or None
    args.owner_token_file = args.owner_token_file or os.environ.get("CAM_OWNER_TOKEN_FILE") or None
    if args.owner_token_file and args.owner_token is None:
        try:
            args.owner_token = read_owner_token(args.owner_token_file)
        except (OSError, ValueError) as error:
            parser.error(f"--owner-token-file: {error}")
    return args


def make_bridge(args: argparse.Namespace) -> Bridge:
    """The bridge with its client: the tokens given, and the owner token kept in its file after every Hello."""
    owner_id = args.owner_id or f"dds-bridge-{args.domain}"
    client = CamClient(args.hub, owner_id, "bridge", args.name or f"DDS bridge (domain {args.domain})",
                       access_token=args.token, owner_token=args.owner_token)
    if args.owner_token_file:
        path = args.owner_token_file
        written = [args.owner_token]

        def keep(status: str) -> None:
            if status == "connected" and client.owner_token and client.owner_token != written[0]:
                write_owner_token(path, client.owner_token)
                written[0] = client.owner_token
                logging.getLogger("cam.bridge").info("owner token of %s kept in %s", owner_id, path)

        client.on_status(keep)
    return Bridge(args.hub, args.domain, owner_id=owner_id, state_reliable=args.state_reliability == "reliable",
                  client=client)


async def run(args: argparse.Namespace) -> None:
    bridge = make_bridge(args)
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    await bridge.start()
    print(f"CAM DDS bridge running: hub {args.hub}, DDS domain {args.domain}", flush=True)
    log = logging.getLogger("cam.bridge")
    while not stop.is_set():
        try:
            await asyncio.wait_for(stop.wait(), args.stats_interval or None)
        except (asyncio.TimeoutError, TimeoutError):
            log.info("counters %s", bridge.counters)
    await bridge.stop()


def main(argv: list[str] | None = None) -> None:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    logging.basicConfig(level=args.log_level, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    logging.getLogger("pysignalr").setLevel(logging.ERROR)  # its own reconnect chatter; ours is logged
    logging.getLogger("websockets").setLevel(logging.ERROR)
    asyncio.run(run(args))


if __name__ == "__main__":
    main()
