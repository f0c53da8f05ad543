"""Run deformgen's work on a Ray cluster: ``generate`` and ``eval`` split
into shards that run as Ray tasks (each a ``deformgen`` subprocess on its
node), retried when they fail, and joined back (``merge``, ``eval-merge``)
into what one unsharded run writes; and ``experiment``, whose stages run as
Ray tasks, each after the stages it needs.

    python -m deformgen_policy.ray generate --address local --shards 4 -- \\
        --task rope --method dg --states 16 --cameras none --out runs/rope-dg
    python -m deformgen_policy.ray eval --address HEAD:6379 --shards 4 \\
        --policy-cmd "deformgen policy serve --checkpoint ck --service {service}" -- \\
        --task rope --states runs/rope-dg/test --cameras none --out runs/eval
    python -m deformgen_policy.ray experiment --address local -- \\
        --task rope --methods src,dg --train 40 --test 30 --out runs/rope-n40

``--address local`` starts a Ray cluster on this machine for the run and
stops it after; any other address is an existing cluster's. Paths in the
arguments after ``--`` must name the same files on every node: a shared
filesystem. Each shard is staged in ``OUT.shards/.staging/`` (or on the
node, ``--local-stage DIR``) and moved into ``OUT.shards/`` only once it
completed, so a shard there is whole; a rerun of the same command skips the
shards already there.
"""

import argparse
import ctypes
import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
import uuid
from collections import deque
from dataclasses import dataclass, field
from typing import Dict, List, Optional

STDERR_TAIL_LINES = 30
"""How much of a failed shard's standard error is reported."""

FORBIDDEN = {
    "generate": ("--shard", "--progress-json", "--hold-after-episodes"),
    "eval": ("--shard", "--progress-json"),
    "experiment": ("--only", "--stages"),
}
"""Options the launcher sets itself, refused after ``--``."""


class LaunchError(Exception):
    """A launch that cannot start: the message says what to change."""


class TaskFailed(Exception):
    """A shard's or a stage's ``deformgen`` exited with an error; carries
    what it was (``shard 1/4``, ``stage `train dg```) and its standard
    error's tail."""

    def __init__(self, what: str, code: int, tail: str):
        super().__init__(f"{what}: deformgen exited with {code}:\n{tail}")
        self.what, self.code, self.tail = what, code, tail

    def __reduce__(self):
        return (TaskFailed, (self.what, self.code, self.tail))


# --- The work, as plain data ------------------------------------------------


@dataclass
class ShardSpec:
    """One shard of a run: what to run and where its output goes."""

    index: int
    count: int
    binary: str
    args: List[str]
    """The command's arguments after the binary, without --out and --shard."""
    final: str
    """Where the complete shard goes (on the shared filesystem)."""
    staging: str
    """Where the shard is made; kept across retries so a retry resumes."""
    resumes: bool
    """Whether a retry resumes from what is staged (generate) or starts afresh (eval)."""
    workers: int
    policy_cmd: Optional[str] = None
    """For eval: a policy server started beside the shard, `{service}` replaced."""
    kill_once: bool = False
    """A hook for tests: the first attempt holds after one episode and kills its Ray worker."""
    marker_dir: str = ""
    """Where the attempts and the kill hook's marker are counted."""

    @property
    def name(self) -> str:
        return f"{self.index}/{self.count}"


def split_passthrough(argv: List[str]):
    """The launcher's arguments and the command's (after ``--``)."""
    if "--" not in argv:
        return argv, []
    cut = argv.index("--")
    return argv[:cut], argv[cut + 1 :]


def option_value(args: List[str], name: str) -> Optional[str]:
    """The value of ``name`` in ``args`` (``--out X`` or ``--out=X``)."""
    for i, arg in enumerate(args):
        if arg == name and i + 1 < len(args):
            return args[i + 1]
        if arg.startswith(name + "="):
            return arg[len(name) + 1 :]
    return None


def without_option(args: List[str], name: str) -> List[str]:
    """``args`` less ``name`` and its value."""
    out, skip = [], False
    for i, arg in enumerate(args):
        if skip:
            skip = False
        elif arg == name:
            skip = True
        elif not arg.startswith(name + "="):
            out.append(arg)
    return out


def check_passthrough(command: str, args: List[str]):
    """Refuses what the launcher sets itself; returns the run's --out."""
    for name in FORBIDDEN[command]:
        if option_value(args, name) is not None or name in args:
            raise LaunchError(f"{name} is set by the launcher for each shard; leave it out of the {command} arguments")
    out = option_value(args, "--out")
    if out is None:
        raise LaunchError(f"give the {command} run's --out after `--` (on a filesystem every node shares)")
    return os.path.abspath(out)


def shard_specs(command, binary, args, out, shards, workers, local_stage=None, policy_cmd=None, kill_shard=None, fail_shard=None):
    """One spec per shard of the run into ``out``."""
    root = out + ".shards"
    base = without_option(args, "--out")
    specs = []
    for i in range(shards):
        name = f"shard-{i}-of-{shards}"
        staging_root = local_stage if local_stage else os.path.join(root, ".staging")
        shard_args = [command, *base]
        if fail_shard == i:
            # A hook for tests: an argument deformgen refuses, every attempt.
            shard_args += ["--workers", "0"]
        specs.append(
            ShardSpec(
                index=i,
                count=shards,
                binary=binary,
                args=shard_args,
                final=os.path.join(root, name),
                staging=os.path.join(staging_root, f"{os.path.basename(out)}-{name}"),
                resumes=command == "generate",
                workers=workers,
                policy_cmd=policy_cmd,
                kill_once=kill_shard == i,
                marker_dir=os.path.join(root, ".attempts"),
            )
        )
    return specs


# --- One shard, on its node -------------------------------------------------


def die_with_parent():
    """Run in the child before exec: it is killed when its Ray worker dies,
    so a retry never shares the staging folder with a survivor."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def count_attempt(spec: ShardSpec) -> int:
    """This attempt's number (from 1), counted in a file beside the shards."""
    os.makedirs(spec.marker_dir, exist_ok=True)
    path = os.path.join(spec.marker_dir, f"shard-{spec.index}-of-{spec.count}")
    attempts = 0
    if os.path.exists(path):
        with open(path) as f:
            attempts = int(f.read().strip() or 0)
    with open(path, "w") as f:
        f.write(str(attempts + 1))
    return attempts + 1


def start_policy_server(spec: ShardSpec, service: str):
    """Starts the shard's policy server and waits for its first line (it listens)."""
    command = shlex.split(spec.policy_cmd.replace("{service}", service))
    server = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=die_with_parent)
    line = server.stdout.readline()
    if not line:
        server.wait()
        raise TaskFailed(f"shard {spec.name}", server.returncode, "the policy server stopped before it listened:\n" + server.stderr.read()[-4000:])
    # Its further output is drained so that it never blocks on a full pipe.
    threading.Thread(target=lambda: server.stdout.read(), daemon=True).start()
    threading.Thread(target=lambda: server.stderr.read(), daemon=True).start()
    return server


def run_shard(spec: ShardSpec, board) -> Dict:
    """Runs one shard to completion and moves it into place; raises
    :class:`TaskFailed` when deformgen fails (Ray retries it)."""
    import ray

    attempt = count_attempt(spec)
    started = time.time()
    node = ray.get_runtime_context().get_node_id()
    if os.path.exists(spec.final):
        return {"shard": spec.index, "node": node, "attempt": attempt, "wall_s": 0.0, "skipped": True}
    if not spec.resumes and os.path.exists(spec.staging):
        # An evaluation cut short is run again from its start.
        shutil.rmtree(spec.staging)
    os.makedirs(os.path.dirname(spec.staging), exist_ok=True)
    args = [spec.binary, *spec.args, "--out", spec.staging, "--shard", spec.name, "--progress-json"]
    if option_value(spec.args, "--workers") is None:
        args += ["--workers", str(max(1, int(spec.workers)))]
    kill = spec.kill_once and attempt == 1
    if kill:
        args += ["--hold-after-episodes", "1"]
    server = None
    if spec.policy_cmd:
        service = f"deformgen/ray/{uuid.uuid4().hex[:12]}/shard-{spec.index}"
        server = start_policy_server(spec, service)
        args += ["--policy", f"iox2:{service}"]
    board.started.remote(spec.index, attempt)
    try:
        child = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=die_with_parent)
        tail: deque = deque(maxlen=STDERR_TAIL_LINES)

        def read_stderr():
            for line in child.stderr:
                tail.append(line.rstrip("\n"))
                if kill and "holding after" in line:
                    # The hook: this worker dies where the test put it, its run held.
                    child.kill()
                    child.wait()
                    os.kill(os.getpid(), signal.SIGKILL)

        reader = threading.Thread(target=read_stderr, daemon=True)
        reader.start()
        for line in child.stdout:
            line = line.strip()
            if line.startswith("{"):
                try:
                    event = json.loads(line)
                except ValueError:
                    continue
                board.event.remote(spec.index, event)
        code = child.wait()
        reader.join()
    finally:
        if server is not None:
            server.kill()
            server.wait()
    if code != 0:
        raise TaskFailed(f"shard {spec.name}", code, "\n".join(tail))
    place(spec.staging, spec.final)
    return {"shard": spec.index, "node": node, "attempt": attempt, "wall_s": time.time() - started, "skipped": False}


def place(staging: str, final: str):
    """Moves a complete shard into place in one rename (copied first when
    it was staged on another filesystem)."""
    os.makedirs(os.path.dirname(final), exist_ok=True)
    try:
        os.rename(staging, final)
    except OSError:
        incoming = f"{final}.incoming-{uuid.uuid4().hex[:8]}"
        shutil.copytree(staging, incoming)
        os.rename(incoming, final)
        shutil.rmtree(staging)


# --- One experiment stage, on its node ---------------------------------------


@dataclass
class StageSpec:
    """One stage of an experiment: ``deformgen experiment ARGS --only NAME``."""

    name: str
    binary: str
    args: List[str]
    """``experiment`` and its arguments, without --only."""
    workers: int


def run_stage(spec: StageSpec, *needed) -> Dict:
    """Runs one experiment stage (``needed``: the reports of the stages it
    waits for, which Ray hands over once they are done); raises
    :class:`TaskFailed` when it fails (Ray retries it, and the stage resumes)."""
    import ray

    started = time.time()
    args = [spec.binary, *spec.args, "--only", spec.name]
    if option_value(spec.args, "--workers") is None:
        args += ["--workers", str(max(1, int(spec.workers)))]
    done = subprocess.run(args, stdin=subprocess.DEVNULL, capture_output=True, text=True, preexec_fn=die_with_parent)
    if done.returncode != 0:
        tail = "\n".join((done.stdout + done.stderr).strip().splitlines()[-STDERR_TAIL_LINES:])
        raise TaskFailed(f"stage `{spec.name}`", done.returncode, tail)
    return {"stage": spec.name, "node": ray.get_runtime_context().get_node_id(), "wall_s": time.time() - started}


def experiment_stages(binary: str, args: List[str]) -> List[Dict]:
    """The experiment's stages in order, each with those it needs, from
    ``deformgen experiment ARGS --stages`` (which claims the folder)."""
    done = subprocess.run([binary, *args, "--stages"], capture_output=True, text=True)
    if done.returncode != 0:
        raise LaunchError(f"deformgen experiment --stages failed:\n{done.stderr.strip()}")
    return [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]


def launch_experiment(opts, passthrough: List[str]):
    """Runs an experiment's stages as Ray tasks, each after those it needs,
    then writes its table on the driver (every stage then being done)."""
    binary = find_binary(opts.deformgen)
    check_passthrough("experiment", passthrough)
    args = ["experiment", *passthrough]
    stages = experiment_stages(binary, args)
    if option_value(passthrough, "--threads") is None:
        # The training threads are a setting (the weights depend on them):
        # every stage gets the ones the folder was claimed with.
        with open(os.path.join(os.path.abspath(option_value(passthrough, "--out")), "experiment.json")) as f:
            args += ["--threads", str(json.load(f)["threads"])]
    ray = connect(opts.address, opts.num_cpus, opts.object_store_mb)
    bar = Bar("experiment", len(stages), "stages")
    failures, reports = [], []
    try:
        task = ray.remote(run_stage).options(
            num_cpus=opts.cpus_per_task,
            max_retries=opts.max_retries,
            retry_exceptions=True,
            scheduling_strategy="SPREAD",
        )
        refs, names = {}, {}
        for stage in stages:
            spec = StageSpec(stage["stage"], binary, args, opts.cpus_per_task)
            ref = task.remote(spec, *[refs[n] for n in stage["after"]])
            refs[stage["stage"]], names[ref] = ref, stage["stage"]
        pending = list(names)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1, timeout=1.0)
            for ref in ready:
                report, failure = outcome(ray, ref, f"stage `{names[ref]}`", opts)
                (reports if report else failures).append(report or failure)
            bar.show(len(reports) + len(failures), [f"{len(failures)} failed"], final=not pending)
    finally:
        ray.shutdown()
    if failures:
        raise LaunchError("\n\n".join(failures) + "\n\nthe finished stages are kept; rerun the same command to run the rest")
    table = subprocess.run([binary, *args], capture_output=True, text=True)
    if table.returncode != 0:
        raise LaunchError(f"deformgen experiment failed:\n{table.stderr.strip()}")
    sys.stdout.write(table.stdout)


# --- Progress ---------------------------------------------------------------


class Board:
    """The shards' progress, gathered on one Ray actor: states perturbed,
    episodes recorded and their successes, per shard."""

    def __init__(self):
        self.counts: Dict[int, Dict[str, int]] = {}
        self.attempts: Dict[int, int] = {}
        self.expected: Dict[int, int] = {}

    def started(self, shard: int, attempt: int):
        self.attempts[shard] = attempt
        # A retried shard resumes: its counts start again from what it redoes.
        self.counts[shard] = {"states": 0, "episodes": 0, "successes": 0}

    def event(self, shard: int, event: Dict):
        counts = self.counts.setdefault(shard, {"states": 0, "episodes": 0, "successes": 0})
        kind = event.get("event")
        if kind == "started" and event.get("stage") == "eval":
            self.expected[shard] = int(event.get("total", 0))
        if kind == "advanced" and event.get("stage") not in ("warp", "replay"):
            counts["states"] += 1
        elif kind == "judged":
            counts["episodes"] += 1
            counts["successes"] += int(bool(event.get("success")))

    def totals(self) -> Dict[str, int]:
        out = {"states": 0, "episodes": 0, "successes": 0}
        for counts in self.counts.values():
            for key in out:
                out[key] += counts[key]
        out["retries"] = sum(a - 1 for a in self.attempts.values())
        out["expected"] = sum(self.expected.values())
        return out


@dataclass
class Bar:
    """One bar for the whole run on standard error, with an ETA."""

    label: str
    total: int
    unit: str
    started: float = field(default_factory=time.time)
    last_shown: int = -1

    def show(self, done: int, parts: List[str], final: bool = False):
        """Draws ``done`` of the total, then ``parts`` (counts as words)."""
        done = min(done, self.total)
        width = 30
        filled = int(width * done / self.total) if self.total else width
        elapsed = time.time() - self.started
        eta = "?"
        if 0 < done < self.total:
            eta = f"{int(elapsed * (self.total - done) / done)}s"
        elif done >= self.total:
            eta = "0s"
        text = ", ".join(
            [f"{self.label} [{'=' * filled}{' ' * (width - filled)}] {done}/{self.total} {self.unit}", *parts, f"{int(elapsed)}s elapsed, ETA {eta}"]
        )
        if sys.stderr.isatty():
            sys.stderr.write("\r" + text + ("\n" if final else ""))
        elif final or done != self.last_shown:
            sys.stderr.write(text + "\n")
        sys.stderr.flush()
        self.last_shown = done


# --- The driver -------------------------------------------------------------


def connect(address: str, num_cpus: Optional[int], object_store_mb: int):
    """Joins the cluster at ``address``, or starts one here for ``local``."""
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    import ray

    if address == "local":
        ray.init(
            num_cpus=num_cpus,
            include_dashboard=False,
            object_store_memory=object_store_mb * 1024 * 1024,
            log_to_driver=False,
            configure_logging=False,
        )
    else:
        ray.init(address=address, log_to_driver=False, configure_logging=False)
    return ray


def find_binary(given: Optional[str]) -> str:
    binary = given or os.environ.get("DEFORMGEN_BIN") or shutil.which("deformgen")
    if not binary:
        raise LaunchError("no deformgen binary: give --deformgen PATH (the same path on every node) or put deformgen on PATH")
    return os.path.abspath(binary) if os.path.exists(binary) else binary


def outcome(ray, ref, what: str, opts):
    """A finished task's report and ``None``, or ``None`` and why ``what``
    (``shard 1/4``, ``stage `train dg```) failed for good."""
    attempts = opts.max_retries + 1
    try:
        return ray.get(ref), None
    except ray.exceptions.RayTaskError as e:
        cause = getattr(e, "cause", None)
        if isinstance(cause, TaskFailed) and cause.what != what:
            return None, f"{what} did not run: {cause.what}, which it needs, failed"
        return None, f"{what} failed after {attempts} attempts: {cause if isinstance(cause, TaskFailed) else e}"
    except ray.exceptions.RayError as e:
        return None, f"{what} was lost after {attempts} attempts: {e}"


def run_shards(ray, specs: List[ShardSpec], opts, bar: Bar, work_of) -> List[Dict]:
    """Runs every shard not yet in place; returns their reports, or raises
    :class:`LaunchError` naming each shard that failed for good."""
    board = ray.remote(num_cpus=0)(Board).remote()
    task = ray.remote(run_shard).options(
        num_cpus=opts.cpus_per_task,
        max_retries=opts.max_retries,
        retry_exceptions=True,
        scheduling_strategy="SPREAD",
    )
    pending = {}
    reports = []
    for spec in specs:
        if os.path.exists(spec.final):
            reports.append({"shard": spec.index, "skipped": True})
        else:
            pending[task.remote(spec, board)] = spec
    failures = []
    done_shards = len(reports)

    def show(final: bool):
        totals = ray.get(board.totals.remote())
        bar.total = max(bar.total, totals["expected"])
        parts = [f"{totals['episodes']} episodes", f"{totals['successes']} successes", f"{done_shards}/{len(specs)} shards", f"{totals['retries']} retries"]
        bar.show(work_of(totals), parts, final)

    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1, timeout=1.0)
        for ref in ready:
            spec = pending.pop(ref)
            report, failure = outcome(ray, ref, f"shard {spec.name}", opts)
            (reports if report else failures).append(report or failure)
            done_shards += 1
        show(final=False)
    show(final=True)
    if failures:
        kept = [s.final for s in specs if os.path.exists(s.final)]
        raise LaunchError("\n\n".join(failures) + f"\n\nthe {len(kept)} complete shards are kept in {os.path.dirname(specs[0].final)}; rerun the same command to retry the rest")
    return reports


def write_report(specs: List[ShardSpec], reports: List[Dict], wall_s: float):
    """``ray-run.json`` beside the shards: where each ran, its attempts, its time."""
    root = os.path.dirname(specs[0].final)
    path = os.path.join(root, "ray-run.json")
    with open(path + ".partial", "w") as f:
        json.dump({"shards": sorted(reports, key=lambda r: r["shard"]), "wall_s": wall_s}, f, indent=2)
    os.replace(path + ".partial", path)


def merge(binary: str, command: List[str], out: str, specs: List[ShardSpec]):
    """Joins the shards into ``out`` with deformgen's own merge."""
    args = [binary, *command, "--out", out, *[s.final for s in specs]]
    done = subprocess.run(args, capture_output=True, text=True)
    if done.returncode != 0:
        raise LaunchError(f"{' '.join(command)} failed:\n{done.stderr.strip()}")
    sys.stdout.write(done.stdout)


def launch(command: str, opts, passthrough: List[str]):
    """Runs ``command`` in shards on the cluster and merges them."""
    if opts.shards < 1:
        raise LaunchError("--shards must be at least 1")
    binary = find_binary(opts.deformgen)
    out = check_passthrough(command, passthrough)
    if command == "eval":
        has_policy = option_value(passthrough, "--policy") is not None
        if has_policy == (opts.policy_cmd is not None):
            raise LaunchError("give exactly one of --policy-cmd (a server started beside each shard) and --policy after `--` (one address every node serves)")
    if os.path.exists(os.path.join(out, "summary.json" if command == "eval" else "stats.json")):
        raise LaunchError(f"{out} holds a finished {command} run already: give another --out or remove it")
    specs = shard_specs(
        command,
        binary,
        passthrough,
        out,
        opts.shards,
        opts.cpus_per_task,
        local_stage=opts.local_stage,
        policy_cmd=getattr(opts, "policy_cmd", None),
        kill_shard=opts.test_kill_shard,
        fail_shard=opts.test_fail_shard,
    )
    if command == "generate":
        states = int(option_value(passthrough, "--states") or 8)
        if option_value(passthrough, "--method") == "src":
            states = 1
        if opts.shards > states:
            raise LaunchError(f"--shards {opts.shards} is more than the run's {states} states: a shard would have none")
        bar = Bar("generate", 2 * states, "steps")

        def work_of(totals):
            return totals["states"] + totals["episodes"]

    else:
        # The shards say how many episodes they make when they start.
        bar = Bar("eval", int(option_value(passthrough, "--episodes") or 1), "episodes")

        def work_of(totals):
            return totals["episodes"]

    started = time.time()
    ray = connect(opts.address, opts.num_cpus, opts.object_store_mb)
    try:
        reports = run_shards(ray, specs, opts, bar, work_of)
    finally:
        ray.shutdown()
    write_report(specs, reports, time.time() - started)
    merge(binary, ["merge"] if command == "generate" else ["eval-merge"], out, specs)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m deformgen_policy.ray", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    helps = {
        "generate": "deformgen generate in shards on a Ray cluster, merged",
        "eval": "deformgen eval in shards on a Ray cluster, merged",
        "experiment": "deformgen experiment's stages as Ray tasks, each after those it needs, then its table",
    }
    for name, what in helps.items():
        s = sub.add_parser(name, help=what, description=what + "; its arguments follow `--`.")
        s.add_argument("--address", required=True, help="the Ray cluster (ray://HOST:PORT or HOST:PORT), or `local` to start one here for the run")
        s.add_argument("--cpus-per-task", type=float, default=1, help="CPUs Ray reserves for each task (and deformgen's --workers, unless given)")
        s.add_argument("--max-retries", type=int, default=2, help="times a failed or lost task is rerun")
        s.add_argument("--deformgen", help="the deformgen binary, at the same path on every node (default: $DEFORMGEN_BIN, then PATH)")
        s.add_argument("--num-cpus", type=int, help="CPUs of the local cluster (with --address local; default: all)")
        s.add_argument("--object-store-mb", type=int, default=100, help="object store of the local cluster (the tasks pass no data through it)")
        if name == "experiment":
            continue
        s.add_argument("--shards", type=int, required=True, help="shards the run is split into")
        s.add_argument("--local-stage", help="stage each shard in this folder on its node and copy it into place when complete (default: beside the output)")
        s.add_argument("--test-kill-shard", type=int, help=argparse.SUPPRESS)
        s.add_argument("--test-fail-shard", type=int, help=argparse.SUPPRESS)
        if name == "eval":
            s.add_argument("--policy-cmd", help="a policy server command started beside each shard on its node, `{service}` replaced by the shard's iceoryx2 service; it must print a line once it listens")
    return p


def main(argv=None) -> int:
    own, passthrough = split_passthrough(sys.argv[1:] if argv is None else argv)
    opts = parser().parse_args(own)
    try:
        if opts.command == "experiment":
            launch_experiment(opts, passthrough)
        else:
            launch(opts.command, opts, passthrough)
    except LaunchError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    # Ray's workers import the launcher by its package name, so the tasks and
    # the exceptions they raise are the same classes here and there.
    from deformgen_policy import ray as launcher

    sys.exit(launcher.main())
