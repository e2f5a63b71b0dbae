"""The HTTP process' store of warm-start data."""

from __future__ import annotations

from app.warmstarts import WarmStartStore


def test_the_store_drops_the_least_recently_used_plans_past_its_count():
    store = WarmStartStore(max_plans=2, max_bytes=10**6)
    store.put("a", b"1")
    store.put("b", b"2")
    assert store.get("a") == b"1"  # "a" is now the most recent
    store.put("c", b"3")
    assert store.get("b") is None and store.get("a") == b"1" and store.get("c") == b"3"
    assert len(store) == 2


def test_the_store_keeps_within_its_bytes_and_refuses_a_blob_larger_than_all():
    store = WarmStartStore(max_plans=100, max_bytes=10)
    store.put("a", b"12345")
    store.put("b", b"12345")
    store.put("c", b"123")
    assert store.get("a") is None and store.nbytes == 8
    store.put("huge", b"x" * 11)
    assert store.get("huge") is None and store.nbytes == 8


def test_plan_ids_are_fresh_hex():
    ids = {WarmStartStore.new_id() for _ in range(100)}
    assert len(ids) == 100 and all(len(i) == 32 and int(i, 16) >= 0 for i in ids)
