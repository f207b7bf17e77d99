"""Stopping a process pool (``brdfdb.workers.stop_pool``): a worker killed while it writes a large
result leaves part of a message in the result pipe; the pool's manager thread must still end, or
the interpreter's exit waits for it forever (``kill PID`` of ``fit --jobs 2`` hung so)."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

from tests import procs

#: The pool, a task whose result (256 MB) takes the pipe many reads, and the stop while the
#: worker is in the write (Linux: /proc/PID/syscall, 1 is write); then the process exits, which
#: joins the manager thread.
_SCRIPT = textwrap.dedent("""
    import sys
    import time
    from concurrent.futures import ProcessPoolExecutor
    from pathlib import Path

    from brdfdb.workers import stop_pool

    def big(marker):
        payload = bytes(256 * 2**20)
        Path(marker).touch()  # the result is made: its pickling and writing follow
        return payload

    if __name__ == "__main__":
        marker = Path(sys.argv[1])
        pool = ProcessPoolExecutor(1)
        pool.submit(big, str(marker))
        while not marker.exists():
            time.sleep(0.001)
        (pid,) = pool._processes
        call = Path(f"/proc/{pid}/syscall")
        while not call.read_text().startswith("1 "):  # in write(2): the result is going into the pipe
            time.sleep(0.0002)
        thread = pool._executor_manager_thread  # the pool forgets it on shutdown
        stop_pool(pool)
        thread.join(60)
        print("manager thread alive:", thread.is_alive(), flush=True)
""")


def test_a_worker_killed_while_writing_its_result_does_not_hang_the_exit(tmp_path: Path) -> None:
    script = tmp_path / "stop.py"
    script.write_text(_SCRIPT)
    ran = subprocess.run([sys.executable, str(script), str(tmp_path / "made")], capture_output=True,
                         text=True, env=procs.env(), timeout=procs.RUN_TIMEOUT_S)
    assert ran.returncode == 0, ran.stderr
    assert ran.stdout.strip() == "manager thread alive: False", ran.stdout + ran.stderr
