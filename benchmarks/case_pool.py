"""Run benchmark cases in spawned processes or in this one: the loop the scoring scripts share."""
from multiprocessing import get_context


def each_result(fn, items, jobs, ordered=True):
    """Yield ``fn(item)`` for every item.

    With ``jobs`` > 1 in that many spawned processes (in item order when ``ordered``, else
    as they finish), else one after another in this process.
    """
    if jobs > 1:
        with get_context("spawn").Pool(jobs) as pool:
            yield from (pool.imap if ordered else pool.imap_unordered)(fn, items)
    else:
        yield from map(fn, items)
