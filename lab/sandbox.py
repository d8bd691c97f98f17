"""Where a student's code runs when it is graded: a sandbox, and limits set from outside.

A submission is untrusted code. It runs in a process of its own (lab/worker.py) started here,
inside bubblewrap (the sandbox Flatpak uses): its own user, process, network, IPC and mount
namespaces, so that it sees only its submission's folder (read-only), a read-only Python with
its packages, a private empty /tmp and a fresh /proc; no network, none of the teacher's files,
no other submission, no grader's output. The limits are the kernel's (setrlimit), set before
the sandbox starts, so the student's code cannot lift them: CPU seconds, memory, processes,
file size, open files, no core dumps. As root the process also drops to a user of its own.
Killing the sandbox's first process ends every process in it (its PID namespace dies).

    kind = available()                 # "bubblewrap 0.8.0", or None
    proc = start(work, kind, [python, "-I", "lab/worker.py", "3", "4"], pass_fds=(3, 4))
"""

import os
import resource
import shutil
import subprocess
import sys
from pathlib import Path

MEMORY = 2 * 2**30  # bytes of address space: NumPy and a tree of 2^20 leaves need far less
PROCESSES = 32  # the sandbox's own (bubblewrap takes two); a fork bomb stops here
FILE_SIZE = 16 * 2**20  # bytes of any one file it writes (its /tmp is also capped)
OPEN_FILES = 256
INSIDE = "/submission"  # where the submission's folder is seen inside the sandbox
FIRST_UID = 200_000  # as root: each sandbox's user is one that no one else has


def available():
    """'bubblewrap <version>' if bubblewrap runs here with its namespaces, else None."""
    bwrap = shutil.which("bwrap")
    if bwrap is None or not sys.platform.startswith("linux"):
        return None
    try:
        probe = subprocess.run([bwrap, "--unshare-all", "--ro-bind", "/", "/", "true"],
                               capture_output=True, timeout=20)  # fmt: skip
        version = subprocess.run([bwrap, "--version"], capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return None
    if probe.returncode != 0:
        return None
    return version.stdout.strip() or "bubblewrap"


def describe(kind):
    """The grade's first line: which sandbox holds the students' code."""
    if kind is None:
        return ("sandbox: none (--unsafe): the students' code runs as this user, in a process "
                "of its own with limits, and can read what this user can")  # fmt: skip
    return (f"sandbox: {kind}: each submission in its own user, process, network and mount "
            "namespaces, seeing its own files, a read-only Python and an empty /tmp")  # fmt: skip


def bind_python():
    """bubblewrap's arguments that show the running Python, its packages and the system's
    shared libraries, read-only, at their own paths."""
    args = []
    for top in ("/usr", "/bin", "/sbin", "/lib", "/lib32", "/lib64", "/libx32"):
        path = Path(top)
        if path.is_symlink():  # a merged /usr: /lib -> usr/lib
            args += ["--symlink", os.readlink(path), top]
        elif path.is_dir():
            args += ["--ro-bind", top, top]
    places = {sys.prefix, sys.base_prefix, sys.exec_prefix, os.path.dirname(sys.executable),
              os.path.dirname(os.path.realpath(sys.executable))}  # fmt: skip
    made = set()
    for place in sorted(places):
        if not place.startswith(("/usr/", "/bin", "/lib")) and os.path.isdir(place):
            for parent in reversed(Path(place).parents[:-1]):  # bubblewrap would make them 0700
                if parent not in made:
                    args += ["--perms", "0755", "--dir", str(parent)]
                    made.add(parent)
            args += ["--ro-bind", place, place]
    return args


def own_processes():
    """How many processes this user runs now (the process limit counts them all)."""
    uid, count = os.getuid(), 0
    for status in Path("/proc").glob("[0-9]*/status"):
        try:
            count += f"Uid:\t{uid}\t" in status.read_text()
        except OSError:
            pass
    return count


def limits(cpu_seconds, processes):
    """What the sandbox's first process does before it becomes bubblewrap: the kernel's
    limits, which every process in the sandbox inherits and none can raise."""

    def apply():
        resource.setrlimit(resource.RLIMIT_CPU, (cpu_seconds, cpu_seconds + 1))
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))
        resource.setrlimit(resource.RLIMIT_FSIZE, (FILE_SIZE, FILE_SIZE))
        resource.setrlimit(resource.RLIMIT_NOFILE, (OPEN_FILES, OPEN_FILES))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
        resource.setrlimit(resource.RLIMIT_NPROC, (processes, processes))

    return apply


def start(work, kind, command, pass_fds, cpu_seconds, slot=0):
    """Start `command` (a list, its program a path) in the submission folder `work`, in the
    sandbox `kind` (None: no sandbox, only the limits), its output to a pipe; the Popen.

    As root, bubblewrap makes the namespaces as root and the command then drops to a user of
    its own (setpriv), which no file outside the sandbox belongs to and whose process count is
    the sandbox's alone; as anyone else, bubblewrap's own user namespace does the same."""
    work = str(Path(work).resolve())
    env = {"PATH": "/usr/bin:/bin", "HOME": "/tmp", "LANG": "C.UTF-8", "PYTHONDONTWRITEBYTECODE": "1",
           "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}  # fmt: skip
    root = os.geteuid() == 0
    processes = PROCESSES if root else own_processes() + PROCESSES
    if kind is None:
        prefix, cwd = [], work
    else:
        uid = str(FIRST_UID + (os.getpid() * 16 + slot) % 1_000_000)
        user = (["--unshare-ipc", "--unshare-pid", "--unshare-net", "--unshare-uts",
                 "--unshare-cgroup-try"] if root else ["--unshare-all", "--uid", "65534",
                                                       "--gid", "65534"])  # fmt: skip
        prefix = ["bwrap", *user, "--die-with-parent", "--new-session", "--clearenv",
                  *bind_python(), "--ro-bind", work, INSIDE, "--chdir", INSIDE,
                  "--proc", "/proc", "--dev", "/dev", "--size", str(64 * 2**20), "--tmpfs", "/tmp"]
        for k, v in env.items():
            prefix += ["--setenv", k, v]
        if root:
            prefix += ["setpriv", f"--reuid={uid}", f"--regid={uid}", "--clear-groups",
                       "--no-new-privs", "--inh-caps=-all", "--bounding-set=-all"]  # fmt: skip
        cwd = "/"
    return subprocess.Popen(prefix + list(command), cwd=cwd, env=env, pass_fds=pass_fds,
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, start_new_session=True,
                            preexec_fn=limits(cpu_seconds, processes))  # fmt: skip
