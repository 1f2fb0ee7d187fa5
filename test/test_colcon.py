"""colcon build of src/ gives an install space where ``ros2 run PKG EXE`` finds and starts every node.

There is no ``ros2`` command here, so the test resolves each executable the way ros2run does
(``ament_index_python.get_package_prefix(pkg)`` + ``lib/<pkg>/<exe>``, executable bit set), starts
each loop node with no arguments, and runs a short passive experiment through the harness with the
install-space executables.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import rclpy

from iso_core.sim.engine import ExperimentSpec
from iso_lab.harness import NODE_PACKAGES, ros_env, run_ros
from iso_lab.testing import ros_context, spin_until

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def install(tmp_path_factory):
    pytest.importorskip("colcon_core")
    ws = tmp_path_factory.mktemp("colcon")
    colcon = Path(sys.executable).parent / "colcon"
    proc = subprocess.run([str(colcon), "--log-base", str(ws / "log"), "build", "--base-paths", str(ROOT / "src"),
                           "--build-base", str(ws / "build"), "--install-base", str(ws / "install"),
                           "--merge-install"], cwd=ws, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    # what `source install/setup.sh` gives a shell
    dump = subprocess.run(["bash", "-c", f". {ws / 'install' / 'setup.sh'} && env -0"], capture_output=True,
                          check=True).stdout.decode()
    env = dict(item.split("=", 1) for item in dump.split("\0") if "=" in item)
    return ws / "install", {k: env[k] for k in ("AMENT_PREFIX_PATH", "PYTHONPATH") if k in env}


def test_ros2run_finds_every_executable_in_the_install_space(install, monkeypatch):
    prefix, env = install
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    from ament_index_python.packages import get_package_prefix, get_package_share_directory
    for package, exe in [*NODE_PACKAGES.values(), ("iso_lab", "isolab")]:
        path = Path(get_package_prefix(package)) / "lib" / package / exe
        assert path.is_file() and os.access(path, os.X_OK), path
        assert prefix in path.parents
    for package, name in (("iso_table", "table"), ("iso_plant", "plant"), ("iso_estimator", "estimator"),
                          ("iso_controller", "commander")):
        assert (Path(get_package_share_directory(package)) / "config" / f"{name}.yaml").is_file()
    # the Fast DDS profile: in share/ and next to the installed nodekit, which loads it
    assert (Path(get_package_share_directory("iso_lab")) / "fastdds_profile.xml").is_file()
    found = subprocess.run([sys.executable, "-c", "from iso_lab import nodekit; print(nodekit.FASTDDS_PROFILE)"],
                           env={**os.environ, **env}, capture_output=True, text=True, check=True).stdout.strip()
    assert prefix in Path(found).parents and Path(found).is_file(), found


def test_installed_nodes_start_with_no_arguments(install):
    prefix, env = install
    names = ("table", "plant", "estimator", "commander")
    with ros_context() as ctx:
        probe = rclpy.create_node("probe", context=ctx)
        child_env = {**ros_env(ctx.get_domain_id()), **env}
        procs = {n: subprocess.Popen([str(prefix / "lib" / NODE_PACKAGES[n][0] / NODE_PACKAGES[n][1])], env=child_env,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT) for n in names}
        try:
            up = spin_until(ctx, [probe], lambda: set(names) <= set(probe.get_node_names()), 120.0)
            alive = {n: p.poll() is None for n, p in procs.items()}
        finally:
            for p in procs.values():
                p.send_signal(signal.SIGINT)
            codes = {n: p.wait(30) for n, p in procs.items()}
        logs = {n: p.stdout.read().decode(errors="replace")[-500:] for n, p in procs.items()}  # type: ignore[union-attr]
        probe.destroy_node()
    assert up and all(alive.values()), logs
    assert codes == dict.fromkeys(names, 0), (codes, logs)


def test_harness_runs_the_install_space_executables(install, monkeypatch, tmp_path):
    prefix, env = install
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    result = run_ros(ExperimentSpec(config="passive", duration_s=0.5), tmp_path / "run")
    assert result.outcome == "completed", result.reason
    nodes = json.loads((result.run_dir / "run.json").read_text())["ros"]["nodes"]
    assert all(Path(n["argv"][0]).is_relative_to(prefix) for n in nodes.values())
