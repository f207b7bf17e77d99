"""Database URLs: which --store values are URLs, and what is shown of them (never the password)."""

from __future__ import annotations

from brdfdb.store.urls import is_url, password, redact_passwords, shown


def test_urls_and_paths():
    assert is_url("postgresql://h/db") and is_url("postgres:///db?host=/run/pg")
    assert not is_url("brdfdb.sqlite") and not is_url("postgresql.sqlite")


def test_shown_urls_have_no_password():
    assert shown("postgresql://bob:s3cr%40t@db.lab:5432/brdf") == "postgresql://bob@db.lab:5432/brdf"
    assert shown("postgresql://bob@h/db?password=zz&sslmode=require") == "postgresql://bob@h/db?sslmode=require"
    assert shown("postgresql:///db?host=/run/pg") == "postgresql:///db?host=/run/pg"
    assert password("postgresql://bob:s3cr%40t@h/db") == "s3cr@t" and password("postgresql://h/db") is None


def test_passwords_are_redacted_anywhere_in_a_message():
    assert redact_passwords("at postgresql://bob:pw@h/db: x") == "at postgresql://bob@h/db: x"
    assert redact_passwords("postgresql:///db?host=/x and /a:b@c") == "postgresql:///db?host=/x and /a:b@c"
