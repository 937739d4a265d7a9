"""The redaction module every writer goes through: URLs, command lines, JSON, log records, models."""

from __future__ import annotations

import logging

import pytest

from longvil.agent.records import Trace
from longvil.config import PipelineConfig, VLMOptions
from longvil.redact import (
    MASK,
    RedactingFilter,
    public_endpoint,
    redact_argv,
    redact_json,
    redact_text,
    redact_url,
    register_secret,
    url_secrets,
)

URL = "http://bob:pa55-Word@example.org:8080/v1?api-key=QK-123456&api-version=2024-06&sig=s1g9"


def test_redact_url_drops_user_info_and_masks_secret_query_values() -> None:
    assert (
        redact_url(URL) == "http://***@example.org:8080/v1?api-key=***&api-version=2024-06&sig=***"
    )
    assert redact_url("https://api.openai.com/v1") == "https://api.openai.com/v1"
    assert public_endpoint(URL) == "http://example.org:8080/v1"
    assert public_endpoint("scripted") == "scripted"


@pytest.mark.parametrize(
    "name", ["key", "api_key", "X-Api-Key", "token", "access_token", "secret", "password", "sig",
             "auth", "Authorization", "pwd"],
)  # fmt: skip
def test_every_secret_looking_parameter_is_masked(name: str) -> None:
    assert redact_url(f"http://h/v1?{name}=VALUE42&model=m") == f"http://h/v1?{name}=***&model=m"


def test_url_secrets_are_the_password_and_secret_query_values() -> None:
    assert sorted(url_secrets(URL)) == ["QK-123456", "pa55-Word", "s1g9"]
    assert url_secrets("http://localhost:8000/v1") == []


def test_redact_text_finds_urls_and_keys_inside_prose() -> None:
    text = f"could not reach {URL}: refused; key sk-abcdefghijkl0123 rejected"
    clean = redact_text(text)
    assert "pa55-Word" not in clean and "QK-123456" not in clean and "sk-abcdefghijkl" not in clean
    assert "example.org:8080/v1" in clean and "api-version=2024-06" in clean


def test_registered_secrets_are_scrubbed_everywhere() -> None:
    register_secret("reg-Secret-77e1")
    register_secret("ab")  # too short to be scrubbed without mangling every text
    data = {"reply": "the key is reg-Secret-77e1.", "list": ["reg-Secret-77e1", 3], "ab": "ab"}
    assert redact_json(data) == {"reply": f"the key is {MASK}.", "list": [MASK, 3], "ab": "ab"}


def test_placeholder_keys_of_local_servers_are_not_masked(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("OPENAI_API_KEY", "EMPTY")  # vLLM's convention
    register_secret("ollama")
    text = "none of the objects is empty; ollama answered"
    assert redact_text(text) == text


def test_redact_argv_masks_urls_in_both_option_forms() -> None:
    argv = ["longvil", "imitate", "--base-url", URL, f"--base-url={URL}", "v.mp4"]
    out = redact_argv(argv)
    assert out[:2] == ["longvil", "imitate"] and out[-1] == "v.mp4"
    assert all("pa55-Word" not in a and "QK-123456" not in a for a in out)
    assert out[3].startswith("http://***@example.org:8080/v1?api-key=***")


def test_log_records_are_scrubbed() -> None:
    record = logging.LogRecord("longvil", logging.WARNING, "x", 1, "retrying %s", (URL,), None)
    RedactingFilter().filter(record)
    assert "pa55-Word" not in record.getMessage() and "QK-123456" not in record.getMessage()


def test_the_trace_and_the_config_never_hold_the_base_urls_credentials() -> None:
    config = PipelineConfig(backend="openai", vlm=VLMOptions(base_url=URL))
    assert config.describe()["vlm"]["base_url"] == redact_url(URL)
    register_secret("trace-Key-0042a")
    trace = Trace(config=config.describe(), error="HTTP 401: bad key trace-Key-0042a")
    dumped = trace.model_dump_json()
    assert "pa55-Word" not in dumped and "trace-Key-0042a" not in dumped
    assert trace.model_dump(mode="json")["error"] == f"HTTP 401: bad key {MASK}"
    assert trace.error == "HTTP 401: bad key trace-Key-0042a"  # the object itself is untouched
