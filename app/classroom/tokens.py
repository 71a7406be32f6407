"""The lecturer's token: made at random or given with ``--instructor-token``, checked for
strength, and compared in constant time (``hmac.compare_digest``)."""

from __future__ import annotations

import hmac
import secrets

__all__ = ["MAX_TOKEN_LENGTH", "MIN_TOKEN_LENGTH", "check_token_strength", "make_token",
           "token_matches"]

MAX_TOKEN_LENGTH = 256
MIN_TOKEN_LENGTH = 12  # shortest token --instructor-token accepts
TOKEN_BYTES = 16  # 128 random bits


def make_token() -> str:
    """A fresh random lecturer token (URL-safe, 128 bits)."""
    return secrets.token_urlsafe(TOKEN_BYTES)


def check_token_strength(token: str) -> str:
    """``token`` without surrounding blanks, or ``ValueError`` if it is too weak to guard the
    lecturer's controls (fewer than ``MIN_TOKEN_LENGTH`` characters, or longer than can be
    typed in).

    >>> check_token_strength(" correct-horse-battery ")
    'correct-horse-battery'
    """
    t = token.strip()
    if len(t) < MIN_TOKEN_LENGTH:
        raise ValueError(f"the instructor token must have at least {MIN_TOKEN_LENGTH} characters "
                         f"(got {len(t)}): anyone in the room could guess a short one. Leave "
                         "--instructor-token out for a random one")
    if len(t) > MAX_TOKEN_LENGTH:
        raise ValueError(f"the instructor token must have at most {MAX_TOKEN_LENGTH} characters")
    return t


def token_matches(expected: str, given: object) -> bool:
    """True if ``given`` is the lecturer's token (constant-time comparison).

    Surrounding blanks are ignored (a pasted token); anything that is not a non-empty string of
    at most ``MAX_TOKEN_LENGTH`` characters is refused without comparing.

    >>> token_matches("s3cret-T0ken", " s3cret-T0ken ")
    True
    >>> token_matches("s3cret-T0ken", "s3cret-t0ken"), token_matches("s3cret-T0ken", None)
    (False, False)
    """
    if not isinstance(given, str) or not expected:
        return False
    given = given.strip()
    if not given or len(given) > MAX_TOKEN_LENGTH:
        return False
    return hmac.compare_digest(expected.encode("utf-8"), given.encode("utf-8"))
