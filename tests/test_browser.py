"""Reading Rerun's web viewer state (``curiobot.commands.browser.step_shown``) from literal messages."""

from __future__ import annotations

from pathlib import Path

import pytest

from curiobot.commands.browser import fields, step_shown


def varint(value: int) -> bytes:
    out = bytearray()
    while True:
        byte, value = value & 0x7F, value >> 7
        out.append(byte | (0x80 if value else 0))
        if not value:
            return bytes(out)


def msg(*items: tuple[int, int | bytes]) -> bytes:
    """A protobuf message of (field number, varint or bytes) items."""
    out = b""
    for number, value in items:
        if isinstance(value, int):
            out += varint(number << 3) + varint(value)
        else:
            out += varint(number << 3 | 2) + varint(len(value)) + value
    return out


def timeline(name: bytes, *rest: tuple[int, int | bytes]) -> bytes:
    return msg((1, msg((1, name))), *rest)


def state(shown: int, newest: int) -> bytes:
    recording = msg(
        (1, msg((10, b"recording:curiobot:gripping-interactive-0"))),
        (2, timeline(b"log_time", (2, 3), (3, msg((1, 1797715977507691300), (2, 1797715985782248792))))),
        (2, timeline(b"sim_time", (2, 2), (3, msg((2, 500_000_000_000))))),
        (2, timeline(b"step", (2, 1), (3, msg((2, newest))), (4, msg((1, newest))))),
        (3, timeline(b"step", (2, 1), (3, msg((1, shown))))),
        (5, 3),
    )
    return msg((1, b"about:recording?app_id=curiobot"), (3, recording), (6, b"0.41.0"))


def test_the_step_shown_and_the_newest_held_are_read_from_the_step_timeline():
    assert step_shown(state(shown=997, newest=1000)) == (997, 1000)
    assert step_shown(state(shown=0, newest=0)) == (0, 0)  # zeros are left out of the encoding
    assert step_shown(state(shown=300, newest=1000), timeline=b"sim_time") is None  # no cursor on it


def test_a_viewer_with_no_recording_yet_shows_no_step():
    assert step_shown(msg((1, b"rerun://_examples.rerun.io:443/catalog"), (6, b"0.41.0"))) is None
    assert step_shown(b"") is None


def test_the_state_of_the_real_viewer_of_a_1000_step_recording():
    """What rerun 0.41's web viewer returned for a finished 1,000-step recording (captured with
    ``curiobot.commands.browser.Chromium.viewer_state``)."""
    real = (Path(__file__).parent / "data" / "viewer_state.bin").read_bytes()
    assert step_shown(real) == (1000, 1000)


def test_bytes_that_are_no_message_are_a_clear_error():
    with pytest.raises(ValueError, match="past the end"):
        fields(b"\x0a\x05ab")
    assert step_shown(b"\x0a\x05ab") is None
