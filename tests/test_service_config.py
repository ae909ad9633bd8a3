"""Settings from the environment: typed, validated, a bad variable named with its rule."""

from __future__ import annotations

import pytest

from jobs.config import Settings, SettingsError


@pytest.mark.parametrize(("name", "value", "rule"), [
    ("SINGMAP_TASK_SECONDS", "five", "valid number"),
    ("SINGMAP_LEASE_SECONDS", "-1", "greater than 0"),
    ("SINGMAP_TASK_SECONDS", "nan", "finite number"),
    ("SINGMAP_FANOUT", "0", "greater than or equal to 1"),
    ("SINGMAP_API_WORKERS", "0", "greater than or equal to 1"),
    ("SINGMAP_API_WORKERS", "1.5", "valid integer"),
    ("REDIS_URL", "localhost:6379", "should match pattern"),
])
def test_a_bad_variable_is_named_with_its_rule(monkeypatch, name, value, rule):
    monkeypatch.setenv(name, value)
    with pytest.raises(SettingsError) as err:
        Settings.from_env()
    assert f"{name}={value!r}" in str(err.value) and rule in str(err.value)


def test_variables_are_typed_and_empty_ones_keep_defaults(monkeypatch):
    monkeypatch.setenv("SINGMAP_TASK_SECONDS", "2.5")
    monkeypatch.setenv("SINGMAP_API_TOKEN", "")
    monkeypatch.setenv("REDIS_URL", "redis://example:6380/1")
    settings = Settings.from_env()
    assert settings.task_seconds == 2.5 and settings.api_token is None
    assert settings.redis_url == "redis://example:6380/1"


def test_to_env_gives_the_same_settings_to_another_process(monkeypatch):
    settings = Settings(redis_url="redis://h:1/0", api_token="tok", fanout=3, max_seconds=60)
    for name, value in settings.to_env().items():
        monkeypatch.setenv(name, value)
    assert Settings.from_env() == settings
