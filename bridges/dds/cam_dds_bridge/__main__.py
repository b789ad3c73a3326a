"""python -m cam_dds_bridge --hub http://localhost:8080/hub --domain 0"""

import argparse
import asyncio
import logging
import signal
import sys

from .bridge import Bridge


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m cam_dds_bridge",
                                     description="Bridge the CAM hub (SignalR) and a DDS domain (Cyclone DDS).")
    parser.add_argument("--hub", default="http://localhost:8080/hub", help="CAM hub URL (default %(default)s)")
    parser.add_argument("--domain", type=int, default=0, help="DDS domain id, 0..232 (default %(default)s)")
    parser.add_argument("--owner-id", default=None, help="the bridge's owner id at the hub (default dds-bridge-<domain>)")
    parser.add_argument("--name", default=None, help="display name at the hub")
    parser.add_argument("--state-reliability", choices=["best-effort", "reliable"], default="best-effort",
                        help="reliability of cam/AgentState writes (default %(default)s)")
    parser.add_argument("--stats-interval", type=float, default=0.0,
                        help="log counters every N seconds (0: never)")
    parser.add_argument("--log-level", default="INFO", choices=["DEBUG", "INFO", "WARNING", "ERROR"])
    args = parser.parse_args(argv)
    if not 0 <= args.domain <= 232:
        parser.error(f"--domain must be between 0 and 232, got {args.domain}")
    return args


async def run(args: argparse.Namespace) -> None:
    bridge = Bridge(args.hub, args.domain, owner_id=args.owner_id, name=args.name,
                    state_reliable=args.state_reliability == "reliable")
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
