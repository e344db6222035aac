"""The token rule: the session's token or the admin token controls; nothing else does."""

from __future__ import annotations

import pytest

from app.live.access import may_control, new_token, require_control
from app.live.errors import Forbidden, Unauthorised


def test_tokens_are_long_and_distinct():
    tokens = {new_token() for _ in range(100)}
    assert len(tokens) == 100 and all(len(t) >= 24 for t in tokens)


def test_the_session_token_and_the_admin_token_control_and_nothing_else():
    own, admin = new_token(), new_token()
    assert may_control(own, own, None) and may_control(own, admin, admin)
    assert not may_control(own, admin, None)  # no admin token set: the same string is just wrong
    assert not may_control(own, new_token(), admin)
    assert not may_control(own, "", admin) and not may_control(own, None, admin)
    assert not may_control(own, own[:-1], admin)


def test_no_token_is_401_and_a_wrong_one_is_403():
    own = new_token()
    with pytest.raises(Unauthorised) as e:
        require_control(own, None, None)
    assert e.value.status == 401 and "Authorization: Bearer" in e.value.message
    with pytest.raises(Forbidden) as f:
        require_control(own, "not-it", None)
    assert f.value.status == 403
    require_control(own, own, None)
