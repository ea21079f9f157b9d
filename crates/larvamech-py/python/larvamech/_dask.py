"""Sweeps on a Dask cluster: chunks of runs mapped over the workers, each on the batched engine.

The plan (base config and axes, validated here) travels to the workers as its TOML document;
each worker runs its chunk's rows with the same code as a local sweep, and the frames are put
back together in run order, so the table is byte for byte the local one.
"""

from __future__ import annotations

import math
from typing import Any

from . import _frame


def _run_chunk(plan, start: int, end: int):
    return _frame(plan.header, plan.kinds, plan.run(start, end))


def run_on(client: Any, plan, chunk: int | None, progress: bool):
    import pandas as pd
    from distributed import as_completed

    n = len(plan)
    if chunk is None:
        workers = max(1, len(client.scheduler_info().get("workers", {})))
        chunk = max(1, math.ceil(n / (4 * workers)))
    starts = list(range(0, n, chunk))
    ends = [min(a + chunk, n) for a in starts]
    [shared] = client.scatter([plan], broadcast=True)
    futures = client.map(_run_chunk, [shared] * len(starts), starts, ends, pure=False)
    from . import _progress

    bar = _progress(n, progress)
    try:
        for future in as_completed(futures):
            if bar is not None:
                i = futures.index(future)
                bar.update(ends[i] - starts[i])
        frames = client.gather(futures)
    except BaseException:
        client.cancel(futures)
        raise
    finally:
        if bar is not None:
            bar.close()
    return pd.concat(frames, ignore_index=True)
