"""ROS domain ids (ros/domain.py, testing.py): the fatal ids refused with a message, leases that
never hand one id to two holders, and the silent exit of a suite run with ROS_DOMAIN_ID=235 gone."""
import os
import signal
import subprocess
import sys
import textwrap

import pytest

from uav_fuzzy_nav.ros import domain


@pytest.mark.parametrize("value", ["233", "235", "-1", "999"])
def test_an_id_fast_dds_cannot_map_is_refused_by_name(value):
    with pytest.raises(domain.DomainIdError, match=rf"ROS_DOMAIN_ID={value} is outside 0-232"):
        domain.check(value)


def test_a_non_integer_id_is_refused_and_an_unset_one_is_none():
    with pytest.raises(domain.DomainIdError, match="not an integer"):
        domain.check("seven")
    assert domain.check(None) is None and domain.check("") is None


def test_ids_between_the_safe_ranges_work_but_are_warned_about():
    assert domain.check("150") == 150 and "ephemeral" in domain.warning(150)
    assert all(domain.warning(d) is None for d in (1, 101, 215, 232))


def test_leases_are_safe_distinct_and_freed_by_release(tmp_path):
    leases = [domain.lease(tmp_path) for _ in range(5)]
    ids = [lease.domain_id for lease in leases]
    assert len(set(ids)) == 5 and all(domain.is_safe(d) and d not in domain.RESERVED for d in ids)
    leases[2].release()
    again = domain.lease(tmp_path)
    assert again.domain_id == ids[2]  # the first free id again
    for lease in leases + [again]:
        lease.release()


def test_an_id_held_by_another_process_is_skipped_until_that_process_dies(tmp_path):
    holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import sys, time
        from uav_fuzzy_nav.ros import domain
        held = domain.lease({str(tmp_path)!r})
        print(held.domain_id, flush=True)
        time.sleep(60)
    """)], stdout=subprocess.PIPE, text=True)
    try:
        held = int(holder.stdout.readline())
        with domain.lease(tmp_path) as mine:
            assert mine.domain_id != held
        holder.send_signal(signal.SIGKILL)  # a killed holder's lock goes with it
        holder.wait(timeout=10)
        with domain.lease(tmp_path) as mine:
            assert mine.domain_id == held
    finally:
        holder.kill()
        holder.wait(timeout=10)


def test_every_id_held_is_a_clear_error(tmp_path):
    held = [domain.lease(tmp_path) for _ in domain.safe_ids()]
    try:
        with pytest.raises(domain.DomainIdError, match="every safe ROS domain id is leased"):
            domain.lease(tmp_path)
    finally:
        for lease in held:
            lease.release()


def test_this_process_runs_in_its_leased_safe_domain():
    assert domain.is_safe(int(os.environ["ROS_DOMAIN_ID"]))
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"


def test_a_suite_started_with_an_unmappable_id_runs_in_a_leased_one(tmp_path):
    """The silent exit: with ROS_DOMAIN_ID=235 inherited, a test that creates a node used to end
    pytest with status 1 and no output (Fast DDS at the first node). The plugin leases a safe
    id before any test module is imported, so the node is created and the test passes."""
    (tmp_path / "conftest.py").write_text("from uav_fuzzy_nav.testing import *  # noqa\n")
    (tmp_path / "test_node.py").write_text(textwrap.dedent("""
        import rclpy

        def test_a_node_comes_up():
            rclpy.init()
            node = rclpy.create_node("domain_probe")
            node.destroy_node()
            rclpy.shutdown()
    """))
    # not the outer run's options: colcon passes them in PYTEST_ADDOPTS (-q, -n, its junit file)
    env = {**{k: v for k, v in os.environ.items() if k != "PYTEST_ADDOPTS"}, "ROS_DOMAIN_ID": "235"}

    def suite(*extra):
        return subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", *extra, str(tmp_path)],
                              capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path)
    control = suite("--noconftest")  # the reproduction: without the plugin, exit 1 and no test report
    assert control.returncode == 1 and "passed" not in control.stdout, control.stdout[-2000:]
    proc = suite()
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "ROS_DOMAIN_ID=235 in the environment is not used" in proc.stdout and "1 passed" in proc.stdout


def test_a_node_given_an_unmappable_id_exits_2_naming_it():
    proc = subprocess.run([sys.executable, "-m", "uav_fuzzy_nav.controller_node"], capture_output=True, text=True,
                          timeout=120, env={**os.environ, "ROS_DOMAIN_ID": "235"})
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-1000:])
    assert "ROS_DOMAIN_ID=235 is outside 0-232" in proc.stderr, proc.stderr[-1000:]
