"""How many cores a run's libraries take: a core for the control loop while a torch model works beside
it (real time), and a fixed share for each of several runs at once (:func:`pin_threads`).

Torch's intra-op threads take every core by default. With real time the navigator's loop, its rover link
and (for ``genie mission run``) the built-in simulator then wait for the scheduler between the model's
operations, and the gaps between commands grow. A model limited to one core fewer than the machine has
leaves one to them; on many cores that costs the model little, on two it halves its speed, which a slow
model pays in plan age while the loop keeps its 10 Hz.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable


def leave_a_core(model: object) -> Callable[[], None]:
    """Limit torch to one thread fewer than the machine's cores while ``model`` (a torch module) runs;
    returns what puts the old limit back. Nothing changes for other models, or where torch already
    uses fewer threads (``OMP_NUM_THREADS``, ``torch.set_num_threads``)."""
    torch = sys.modules.get("torch")  # a model that is a torch module has imported it
    if torch is None or not isinstance(model, torch.nn.Module):
        return lambda: None
    before = torch.get_num_threads()
    want = max(1, (os.cpu_count() or 1) - 1)
    if before <= want:
        return lambda: None
    torch.set_num_threads(want)
    return lambda: torch.set_num_threads(before)


def pin_threads(n: int) -> None:
    """Hold this process's torch, BLAS/OpenMP and OpenCV thread pools to ``n`` threads.

    For a process that runs suite runs beside others (a worker process, a Ray task): each pool sizes
    itself to the whole machine by default, so k runs at once would start k × cores threads and spend
    their time switching. The environment variables cover libraries loaded later; the calls, those
    already loaded. It stays for the life of the process, which is only ever a worker's.
    """
    n = max(1, int(n))
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
        os.environ[var] = str(n)
    from threadpoolctl import threadpool_limits

    threadpool_limits(n)
    torch = sys.modules.get("torch")
    if torch is not None and torch.get_num_threads() != n:
        torch.set_num_threads(n)
    cv2 = sys.modules.get("cv2")
    if cv2 is not None:
        cv2.setNumThreads(n)
