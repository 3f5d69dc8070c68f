"""The thread policy of a training job (uav_marl.training.threads) and OpenMP's wait policy
set by the console scripts before torch loads (uav_marl.cli)."""

import contextlib
import os
import subprocess
import sys
import textwrap
import time

import pytest

from tests.helpers import REPO, compose_config
from uav_marl.cli import set_openmp_wait_policy
from uav_marl.cpus import CpuLoad, cgroup_quota_cores, usable_cores
from uav_marl.training.threads import SpeedWatch, choose_threads, launcher_share
from uav_marl.training.validate import validate

JOBLIB = "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher"


def python(code: str, env: dict | None = None) -> str:
    out = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return out.stdout.strip()


def test_auto_takes_every_usable_core_for_one_job_on_a_quiet_machine():
    assert usable_cores() == min(len(os.sched_getaffinity(0)), cgroup_quota_cores() or 10**6)
    assert choose_threads(0, cores=usable_cores(), other_load=0.0).threads == usable_cores()
    assert choose_threads(0, cores=6, other_load=None).threads == 6  # load unknown: all


def test_auto_leaves_the_cores_other_processes_keep_busy():
    assert choose_threads(0, cores=2, other_load=1.0).threads == 1
    assert choose_threads(0, cores=2, other_load=0.9).threads == 1
    assert choose_threads(0, cores=2, other_load=0.3).threads == 2  # a burst is not a busy core
    assert choose_threads(0, cores=8, other_load=2.8).threads == 5
    assert choose_threads(0, cores=2, other_load=5.0).threads == 1  # never below one
    said = choose_threads(0, cores=2, other_load=1.0).reason
    assert "2 usable core(s)" in said and "~1.0 busy with other processes" in said


def test_a_joblib_sweep_of_two_jobs_on_two_cores_gets_one_thread_per_job():
    share = launcher_share({"_target_": JOBLIB, "n_jobs": 2}, cores=2)
    assert share == 1
    for other in (0.0, 1.0):  # whether or not the other job is running yet
        choice = choose_threads(0, cores=2, share=share, other_load=other)
        assert choice.threads == 1 and "a share of 1 per multirun job" in choice.reason


def test_an_explicit_value_wins_and_a_resume_reuses_the_runs_count():
    assert choose_threads(3, cores=2, share=1, other_load=2.0).threads == 3
    assert "more than the 2 usable cores" in choose_threads(3, cores=2).reason
    assert choose_threads(0, cores=2, other_load=0.0, resumed=1).threads == 1
    assert choose_threads(0, cores=2, other_load=1.0, resumed=2).threads == 2
    assert choose_threads(0, cores=2, resumed=4).threads == 2  # a smaller machine now
    assert choose_threads(2, cores=2, resumed=1).threads == 2


def test_a_bad_value_is_refused_naming_the_key():
    with pytest.raises(ValueError, match=r"experiment\.torch_threads must be an integer >= 0"):
        validate(compose_config("experiment=smoke", "experiment.torch_threads=-1"))
    with pytest.raises(ValueError, match=r"experiment\.torch_threads"):
        choose_threads(-2, cores=2)


@pytest.mark.slow
def test_a_restricted_cpu_affinity_is_respected():
    """A process pinned to one core (taskset, a cpuset, a Slurm allocation) gets 1 thread."""
    first = min(os.sched_getaffinity(0))
    got = python(
        f"""
        import os
        os.sched_setaffinity(0, {{{first}}})
        from uav_marl.cpus import usable_cores
        from uav_marl.training.threads import choose_threads
        print(usable_cores(), choose_threads(0, cores=usable_cores(), other_load=0.0).threads)
        """
    )
    assert got == "1 1"


def test_cgroup_quota_bounds_the_cores(tmp_path):
    (tmp_path / "cpu.max").write_text("150000 100000\n")
    assert cgroup_quota_cores(tmp_path / "cpu.max") == 2
    (tmp_path / "cpu.max").write_text("max 100000\n")
    assert cgroup_quota_cores(tmp_path / "cpu.max") is None
    assert cgroup_quota_cores(tmp_path / "absent") is None


@pytest.mark.slow
@pytest.mark.skipif(not os.path.exists("/proc/stat"), reason="reads /proc/stat (Linux)")
def test_cpu_load_sees_a_busy_process_and_not_its_own_work():
    first = min(os.sched_getaffinity(0))
    load = CpuLoad(cpus=[first])
    if load.other(0.3) > 0.3:
        pytest.skip(f"core {first} is busy with other work: the test needs a quiet one")
    allowed = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {first})
    try:
        sum(i * i for i in range(3_000_000))  # this process's own work is not another's load
        assert load.other() < 0.3
    finally:
        os.sched_setaffinity(0, allowed)
    spin = subprocess.Popen(
        [sys.executable, "-c", f"import os; os.sched_setaffinity(0, {{{first}}})\nwhile 1: pass"]
    )
    try:
        load.other(0.2)  # the spinner's start-up
        assert load.other(0.5) > 0.7
    finally:
        spin.kill()
        spin.wait()


def test_cpu_load_without_proc_stat_infers_nothing(tmp_path):
    assert CpuLoad(proc_stat=tmp_path / "absent").other(0.06) is None


class FixedLoad:
    def __init__(self, other):
        self.value = other

    def other(self, min_window_s=0.0):
        return self.value


def test_speed_watch_warns_once_when_iterations_slow_down(caplog):
    watch = SpeedWatch(2, 2, load=FixedLoad(0.0))
    said = [watch.observe(fps) for fps in [900, 3000, 3100, 2900, 3050, 3000, 2950, 3000]]
    assert not any(said)  # a slow first iteration is warm-up, not a slow-down
    said = [watch.observe(1000) for _ in range(8)]
    warnings = [s for s in said if s]
    assert len(warnings) == 1 and "0.33x the speed of this run's first" in warnings[0]
    assert "experiment.torch_threads=1" in warnings[0]
    assert caplog.text.count("0.33x the speed") == 1


def test_speed_watch_warns_when_other_processes_crowd_the_threads():
    watch = SpeedWatch(2, 2, load=FixedLoad(1.0))
    said = [watch.observe(3000) for _ in range(5)]
    assert said[:4] == [None] * 4 and "oversubscribed" in said[4] and "~1.0 of 2" in said[4]
    assert "experiment.torch_threads=1" in said[4]
    assert not any(watch.observe(3000) for _ in range(10))  # once
    quiet = SpeedWatch(1, 2, load=FixedLoad(1.0))  # one thread beside one busy core: fits
    assert not any(quiet.observe(3000) for _ in range(20))
    alone = SpeedWatch(1, 1, load=FixedLoad(1.0))
    said = [s for s in (alone.observe(3000) for _ in range(10)) if s]
    assert len(said) == 1 and "one thread already" in said[0]


def clean_env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT")}
    return {**env, **extra}


CHECK_POLICY = """
    import os, sys
    import uav_marl.cli.train  # what the uav-marl-train console script imports
    import uav_marl.cli as cli
    print(os.environ.get("OMP_WAIT_POLICY"), cli.WAIT_POLICY_SET, cli.SET_BEFORE_TORCH,
          "torch" in sys.modules)
    """


def test_the_wait_policy_is_passive_on_a_shared_machine_and_a_users_value_wins():
    environ = {}
    assert set_openmp_wait_policy(environ, other_load=1.0) and environ == {
        "OMP_WAIT_POLICY": "PASSIVE"
    }
    environ = {}
    assert not set_openmp_wait_policy(environ, other_load=0.2) and environ == {}  # quiet
    for key, value in (("OMP_WAIT_POLICY", "ACTIVE"), ("GOMP_SPINCOUNT", "1000")):
        environ = {key: value}
        assert not set_openmp_wait_policy(environ, other_load=2.0)
        assert environ == {key: value}


@contextlib.contextmanager
def spinner():
    """A process that keeps one core busy."""
    spin = subprocess.Popen([sys.executable, "-c", "while 1: pass"])
    try:
        time.sleep(0.3)
        yield
    finally:
        spin.kill()
        spin.wait()


@pytest.mark.slow
def test_the_console_scripts_set_the_wait_policy_before_torch_is_imported():
    with spinner():  # a shared machine: the policy is set, before torch loads
        assert python(CHECK_POLICY, clean_env()) == "PASSIVE True True True"


@pytest.mark.slow
def test_on_a_quiet_machine_the_console_scripts_keep_openmps_default_spin():
    if (CpuLoad().other(0.3) or 0.0) > 0.3:
        pytest.skip("the machine is busy with other work: the test needs it quiet")
    assert python(CHECK_POLICY, clean_env()) == "None False True True"


@pytest.mark.slow
@pytest.mark.parametrize("key,value", [("OMP_WAIT_POLICY", "ACTIVE"), ("GOMP_SPINCOUNT", "1000")])
def test_a_wait_policy_already_in_the_environment_is_left_alone(key, value):
    expected = "ACTIVE" if key == "OMP_WAIT_POLICY" else "None"
    with spinner():
        assert python(CHECK_POLICY, clean_env(**{key: value})) == f"{expected} False True True"


@pytest.mark.slow
def test_a_training_pinned_to_one_core_says_one_thread_and_the_wait_policy(tmp_path):
    """The console script under a one-core affinity (as ``taskset -c 0`` would start it)."""
    first = min(os.sched_getaffinity(0))
    run_dir = tmp_path / "run"
    script = os.path.join(os.path.dirname(sys.executable), "uav-marl-train")
    subprocess.run(
        [script, "experiment=smoke", "experiment.iterations=2", "experiment.eval_episodes=0",
         "experiment.figures=false", "experiment.progress=false", f"hydra.run.dir={run_dir}"],
        cwd=REPO, env=clean_env(), preexec_fn=lambda: os.sched_setaffinity(0, {first}),
        check=True, capture_output=True,
    )  # fmt: skip
    said = (run_dir / "train.log").read_text()
    assert "torch threads 1 (auto: 1 usable core(s)" in said
    assert "gradient workers 1," in said and "OMP_WAIT_POLICY " in said
