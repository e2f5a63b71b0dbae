"""The HTTP process' store of recent plans (warm-start data and answer bodies)."""

from __future__ import annotations

from app.recent_plans import RecentPlans


def test_the_store_drops_the_least_recently_used_plans_past_its_count():
    store = RecentPlans(max_plans=2, max_bytes=10**6)
    store.put("a", b"1", b"{a}")
    store.put("b", b"2", b"{b}")
    assert store.warm_start("a") == b"1"  # "a" is now the most recent
    store.put("c", b"3", b"{c}")
    assert store.warm_start("b") is None and store.body("b") is None
    assert store.warm_start("a") == b"1" and store.body("c") == b"{c}"
    assert len(store) == 2


def test_reading_a_body_makes_that_plan_the_most_recent():
    store = RecentPlans(max_plans=2, max_bytes=10**6)
    store.put("a", b"1", b"{a}")
    store.put("b", b"2", b"{b}")
    assert store.body("a") == b"{a}"
    store.put("c", b"3", b"{c}")
    assert store.body("a") == b"{a}" and store.body("b") is None


def test_the_store_counts_both_parts_of_a_plan_and_refuses_one_larger_than_all():
    store = RecentPlans(max_plans=100, max_bytes=10)
    store.put("a", b"123", b"45")
    store.put("b", b"123", b"45")
    store.put("c", b"12", b"3")
    assert store.body("a") is None and store.nbytes == 8
    store.put("huge", b"x" * 6, b"y" * 5)
    assert store.body("huge") is None and store.nbytes == 8


def test_putting_a_plan_id_again_replaces_it_and_its_bytes():
    store = RecentPlans(max_plans=10, max_bytes=100)
    store.put("a", b"1234", b"5678")
    store.put("a", b"1", b"2")
    assert store.body("a") == b"2" and store.nbytes == 2 and len(store) == 1


def test_plan_ids_are_fresh_hex():
    ids = {RecentPlans.new_id() for _ in range(100)}
    assert len(ids) == 100 and all(len(i) == 32 and int(i, 16) >= 0 for i in ids)
