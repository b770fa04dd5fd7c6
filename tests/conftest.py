"""Fixtures for the ROS 2 tests: the bags, and a way to start the release node.

Every DDS test must run inside a private network namespace (tests/run makes one); this refuses
to start a node outside one, so no test can send a packet off the machine."""

import itertools
import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest

REPO = pathlib.Path(__file__).resolve().parent.parent
NODE = os.environ.get("LOOPDYN_NODE_BIN", str(REPO / "target" / "release" / "loopdyn_node"))
sys.path.insert(0, str(REPO / "tests"))

_domains = itertools.count(11)

# The node's side of the path that loses nothing, even on a loaded machine (README, "Zero
# loss"): a reliable subscription deep enough for the longest stall of its event loop (10 s at
# 1 kHz). replay.py publishes and records reliably, 100 000 deep.
ZERO_LOSS = ("-p", "joint_states_reliability:=reliable", "-p", "joint_states_depth:=10000")


def in_private_netns():
    """True when the only network interface is loopback (/proc/net/dev is per namespace)."""
    lines = pathlib.Path("/proc/net/dev").read_text().splitlines()[2:]
    return [line.split(":")[0].strip() for line in lines] == ["lo"]


@pytest.fixture(scope="session")
def bags(tmp_path_factory):
    import make_bags

    out = tmp_path_factory.mktemp("bags")
    make_bags.main(out)
    return out


class RunningNode:
    def __init__(self, args, domain, log, exe=NODE):
        self.domain = domain
        self.log = log
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        self.proc = subprocess.Popen([exe, "--ros-args", *args], stdout=open(log, "w"), stderr=subprocess.STDOUT, env=env)

    def stop(self, sig=signal.SIGINT, timeout=5.0):
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode

    def output(self):
        return pathlib.Path(self.log).read_text()


@pytest.fixture
def domain():
    return next(_domains)


@pytest.fixture
def start_node(tmp_path, domain):
    if not in_private_netns():
        pytest.fail("DDS tests must run in a private network namespace: use tests/run")
    nodes = []

    def start(*args, exe=NODE):
        n = RunningNode(list(args), domain, tmp_path / f"node{len(nodes)}.log", exe)
        nodes.append(n)
        return n

    yield start
    for n in nodes:
        n.stop()


@pytest.fixture
def replay(tmp_path, domain):
    """replay(bag, *args) -> (summary, {topic: [(receive ns, msg)]}) through tests/replay.py."""
    import json

    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)

    def run(bag, *args, timeout=90):
        out = tmp_path / f"rec_{pathlib.Path(bag).name}_{time.monotonic_ns()}"
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        p = subprocess.run([sys.executable, str(REPO / "tests" / "replay.py"), str(bag), "--record", str(out), *args],
                           capture_output=True, text=True, env=env, timeout=timeout)
        assert p.returncode == 0, f"replay failed ({p.returncode}): {p.stderr}"
        summary = json.loads(p.stdout.strip().splitlines()[-1])
        rec = {}
        with Reader(out) as r:
            for c, t, raw in r.messages():
                rec.setdefault(c.topic, []).append((t, ts.deserialize_cdr(raw, c.msgtype)))
        return summary, rec

    return run
