"""viewer/lab_access.py: token, Origin, request budget, the control lease and takeover (no ROS)."""
import pytest

from ipb_bringup.viewer.lab_access import LEASE_S, LabAccess, LabRefusal, TokenBucket, new_token

ORIGIN = "http://127.0.0.1:8766"


@pytest.fixture
def access():
    return LabAccess("s3cret", {ORIGIN}, rate=10.0, burst=3)


def _code(fn, *args, **kw):
    with pytest.raises(LabRefusal) as info:
        fn(*args, **kw)
    return info.value.code, str(info.value)


@pytest.mark.parametrize("headers", [{}, {"x-ipb-token": "wrong"}, {"x-ipb-token": ""},
                                     {"x-ipb-token": "s3cret", "origin": "http://evil.example"},
                                     {"x-ipb-token": "s3cret", "origin": "http://127.0.0.1:9999"},
                                     {"x-ipb-token": "s3cret", "origin": "null"}])
def test_missing_wrong_token_or_foreign_origin_is_403(access, headers):
    code, text = _code(access.check_headers, headers, 0.0)
    assert code == 403 and ("token" in text or "origin" in text)


@pytest.mark.parametrize("headers", [{"x-ipb-token": "s3cret"}, {"x-ipb-token": "s3cret", "origin": ORIGIN}])
def test_the_token_from_the_page_or_a_tool_passes(access, headers):
    access.check_headers(headers, 0.0)


def test_a_flood_is_refused_with_429_and_the_budget_refills(access):
    ok = {"x-ipb-token": "s3cret"}
    for _ in range(3):
        access.check_headers(ok, 0.0)
    assert _code(access.check_headers, ok, 0.0)[0] == 429
    access.check_headers(ok, 0.1)  # 10/s: one more after 0.1 s


def test_token_bucket_rate_and_burst():
    bucket = TokenBucket(rate=2.0, burst=2)
    assert [bucket.take(0.0) for _ in range(3)] == [True, True, False]
    assert bucket.take(0.5) and not bucket.take(0.5)


def test_second_page_is_told_who_holds_control_until_the_lease_lapses(access):
    access.claim("a", "Ada", 0.0)
    code, text = _code(access.claim, "b", "Bob", 1.0)
    assert code == 409 and "held by Ada" in text
    access.claim("b", "Bob", LEASE_S + 0.5)  # Ada silent for longer than the lease
    assert access.holder_info(LEASE_S + 1.0)["name"] == "Bob"


def test_takeover_moves_control_and_the_old_holder_is_told_by_whom(access):
    access.claim("a", "Ada", 0.0)
    access.claim("b", "Bob", 1.0, takeover=True)
    assert access.holder_info(1.0)["client"] == "b"
    code, text = _code(access.claim, "a", "Ada", 2.0)
    assert code == 409 and "taken over by Bob" in text


def test_disarm_is_never_blocked_by_the_lease_and_does_not_take_control(access):
    access.claim("a", "Ada", 0.0)
    access.claim("b", "Bob", 1.0, safe=True)
    assert access.holder_info(1.0)["client"] == "a"


def test_tokens_are_fresh_and_an_empty_one_is_refused():
    assert new_token() != new_token() and len(new_token()) >= 32
    with pytest.raises(ValueError):
        LabAccess("", {ORIGIN})
