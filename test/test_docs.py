"""The documentation a newcomer reads: README short, every link and anchor resolving, the site
building strictly, every command quoted in README and docs/ existing, and README's tour run as
written (in a scratch directory, in this process's leased ROS domain)."""
import os
import re
import signal
import subprocess
import sys
import time
import unicodedata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))
PAGES = [README, *DOCS]


def slug(title: str) -> str:
    """Python-Markdown's toc slug (what mkdocs uses for anchors)."""
    value = unicodedata.normalize("NFKD", title)
    value = re.sub(r"[^\w\s-]", "", value).strip().lower()
    return re.sub(r"[-\s]+", "-", value)


def outside_code(text: str) -> str:
    """The text with fenced code blocks and inline code removed."""
    text = re.sub(r"^```.*?^```", "", text, flags=re.M | re.S)
    return re.sub(r"`[^`\n]*`", "", text)


def anchors(path: Path) -> set[str]:
    heads = re.findall(r"^#+\s+(.*?)\s*$", re.sub(r"^```.*?^```", "", path.read_text(), flags=re.M | re.S), re.M)
    return {slug(h) for h in heads}


def code_blocks(path: Path) -> list[str]:
    return re.findall(r"^```(?:bash|sh)\n(.*?)^```", path.read_text(), flags=re.M | re.S)


def commands(path: Path) -> list[str]:
    """Each command line of the page's shell blocks, continuation lines joined."""
    out = []
    for block in code_blocks(path):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split("  #")[0].strip()
            if line and not line.startswith("#"):
                out.append(line)
    return out


def test_readme_is_a_front_door_of_at_most_300_lines():
    assert len(README.read_text().splitlines()) <= 300


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_link_and_anchor_resolves(page):
    bad = []
    for target in re.findall(r"\]\(([^)\s]+)\)", outside_code(page.read_text())):
        if re.match(r"[a-z]+://", target):
            continue
        file, _, anchor = target.partition("#")
        dest = (page.parent / file).resolve() if file else page
        if not dest.exists():
            bad.append(f"{target}: no file {dest}")
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            bad.append(f"{target}: no heading #{anchor} in {dest.name}")
    assert not bad, bad


def test_the_docs_site_builds_with_no_broken_link(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(ROOT / "mkdocs.yml"),
                           "-d", str(tmp_path / "site")], capture_output=True, text=True, timeout=300,
                          env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert (tmp_path / "site" / "index.html").exists()


def quoted_modules() -> list[str]:
    mods = set()
    for page in PAGES:
        for cmd in commands(page):
            mods |= set(re.findall(r"python -m ((?:uav_fuzzy_nav|uav_fuzzy_sim)[\w.]*)", cmd))
    return sorted(mods)


def quoted_make_targets() -> list[str]:
    text = "\n".join(p.read_text() for p in PAGES)
    return sorted(set(re.findall(r"`make ([a-z][\w-]*)", text)) | {t for p in PAGES for c in commands(p)
                                                                for t in re.findall(r"^make ([a-z][\w-]*)", c)})


#: modules that run without argparse: the nodes take --ros-args, the warm-up no flags
NO_HELP = ("uav_fuzzy_nav.detector_node", "uav_fuzzy_nav.controller_node", "uav_fuzzy_nav.traffic_node",
           "uav_fuzzy_nav.ardupilot_node", "uav_fuzzy_nav.mavlink_node",
           "uav_fuzzy_sim.sim_node",
           "uav_fuzzy_sim.warmup", "uav_fuzzy_sim.compiled")


@pytest.mark.parametrize("module", quoted_modules())
def test_every_quoted_command_exists_and_answers_help(module):
    if module in NO_HELP:  # they run in the graph and tour tests
        import importlib.util
        assert importlib.util.find_spec(module) is not None, module
        return
    proc = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, (module, proc.stderr[-1000:])
    assert "usage" in proc.stdout.lower(), (module, proc.stdout[:500])


def test_every_quoted_make_target_exists():
    targets = quoted_make_targets()
    assert {"demo", "test", "bench", "montecarlo", "study", "faults", "docs"} <= set(targets), targets
    for t in targets:
        proc = subprocess.run(["make", "-n", "-C", str(ROOT), t], capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0 and "No rule" not in proc.stderr, (t, proc.stderr)


def tour_block(pattern: str, page: Path = README) -> str:
    blocks = [b for b in code_blocks(page) if re.search(pattern, b)]
    assert len(blocks) == 1, pattern
    return blocks[0]


def bash(block: str, cwd: Path, timeout: float) -> subprocess.CompletedProcess:
    """``block`` as README shows it, in a shell prepared as README says (venv and setup sourced)."""
    prep = f"source {ROOT}/.venv/bin/activate && source {ROOT}/install/setup.bash && cd {cwd} && "
    return subprocess.run(["bash", "-ec", prep + block], capture_output=True, text=True, timeout=timeout,
                          cwd=cwd, start_new_session=True)


@pytest.mark.timeout(1200)  # four blocks of commands (about 3 min)
@pytest.mark.after_realtime  # the live view is a real-time run
def test_the_tour_flies_records_replays_and_evaluates_as_written(tmp_path):
    fly = bash(tour_block(r"uav_fuzzy_sim\.run --scenario"), tmp_path, 600)
    assert fly.returncode == 0, fly.stderr[-2000:]
    for runner in ("inproc", "graph"):
        run = tmp_path / "tour" / runner / "s5_slow_uav_intruder"
        assert all((run / f).exists() for f in ("metrics.json", "trajectory.csv", "trajectory.png")), runner
    watch = tour_block(r"--record").splitlines()
    rec = bash("\n".join(watch[:2]), tmp_path, 600)  # record, replay
    assert rec.returncode == 0 and "result: MATCH" in rec.stdout, rec.stdout[-2000:] + rec.stderr[-2000:]
    live = bash(watch[2], tmp_path, 300)  # the live view: a real-time run serving Foxglove
    assert live.returncode == 0, live.stderr[-2000:]
    assert "liveview: ws://127.0.0.1:8765" in (tmp_path / "tour" / "live" / "liveview.log").read_text()
    mc = bash(tour_block(r"montecarlo --generate"), tmp_path, 900)
    assert mc.returncode == 0, mc.stderr[-2000:]
    report = (tmp_path / "tour" / "mc" / "report.md").read_text()
    assert "p_los" in report and "risk" in report


def test_the_tour_plugs_a_foreign_vehicle_in_as_written(tmp_path, foreign_rclpy):
    """The detector and controller started by README's block come up and command a foreign
    vehicle: a plain rclpy node sees ``nav_mode`` and ``cmd_vel`` from them on its topics; the
    hot standby started beside them as docs/fault-campaign.md shows comes up on its own name
    with the controller's params (its ``nav_mode_standby``)."""
    from geometry_msgs.msg import Twist
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String
    node, executor = foreign_rclpy("tour_vehicle", int(os.environ["ROS_DOMAIN_ID"]))
    got = {"mode": [], "cmd": []}
    node.create_subscription(String, "nav_mode", lambda m: got["mode"].append(m.data),
                             QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    node.create_subscription(String, "nav_mode_standby", lambda m: got.setdefault("standby", []).append(m.data),
                             QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    node.create_subscription(Twist, "/my_uav/cmd_vel", got["cmd"].append, 10)
    block = tour_block(r"detector_node --ros-args") + "\n" + tour_block(r"standby:=true", ROOT / "docs" / "fault-campaign.md")
    prep = f"source {ROOT}/.venv/bin/activate && source {ROOT}/install/setup.bash && cd {tmp_path} && "
    shell = subprocess.Popen(["bash", "-ec", prep + block + "\nwait"], cwd=tmp_path, start_new_session=True,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (got["mode"] and len(got["cmd"]) >= 5 and got.get("standby")):
            executor.spin_once(timeout_sec=0.1)
        assert got["mode"] and got["mode"][-1] == "WAITING", got["mode"]
        assert got.get("standby") == ["WAITING"], got.get("standby")
        assert len(got["cmd"]) >= 5  # commanding every period from the start (a loiter while WAITING)
    finally:
        os.killpg(shell.pid, signal.SIGTERM)
        try:
            shell.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(shell.pid, signal.SIGKILL)
            shell.communicate(timeout=10)
    deadline = time.monotonic() + 15  # the two nodes stop within their teardown deadline (3 s)
    while (left := subprocess.run(["pgrep", "-g", str(shell.pid)], capture_output=True, text=True).stdout.split()) \
            and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not left, subprocess.run(["ps", "-o", "pid,stat,etime,args", "-p", ",".join(left)], capture_output=True,
                                    text=True).stdout
