"""Contracts: keys, one type per key, the codec's round trips and its typed errors."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import msgpack
import pytest
import zenoh
from hypothesis import given, settings
from hypothesis import strategies as st

from curiobot.registry import build, loop_specs
from curiobot.shared import codec
from curiobot.shared import messages as m
from curiobot.shared.keys import SUFFIX_OF, TOPICS, Keys
from curiobot.shared.loading import load_run_config
from tests.examples import EXAMPLES

ROOT = Path(__file__).resolve().parent.parent


def test_every_key_sits_under_one_prefix_and_robot():
    keys = Keys("r2")
    assert all(k.startswith("curiobot/r2/") for k in keys.all_topics())
    assert keys.alive("world") == "curiobot/r2/alive/world"
    with pytest.raises(ValueError):
        Keys("a/b")


def test_one_type_per_key():
    assert len(set(TOPICS.values())) == len(TOPICS)
    assert set(SUFFIX_OF) == set(TOPICS.values())


def test_every_subscribed_key_is_matched_by_a_published_key():
    keys = Keys()
    cfg = load_run_config(condition="interactive")
    subscribed = {cls for s in loop_specs(cfg) for cls in build(s.name, cfg).inputs}
    published = {type(e) for e in EXAMPLES}  # every type some service or tool publishes
    for cls in subscribed:
        sub = zenoh.KeyExpr(keys.subscribe_key(cls))
        assert any(sub.intersects(zenoh.KeyExpr(keys.publish_key(p, "tutor"))) for p in published), cls
    assert zenoh.KeyExpr(keys.alive_any).intersects(zenoh.KeyExpr(keys.alive("world")))


def test_no_key_string_is_spelled_outside_keys_py():
    pattern = re.compile(r"[\"']curiobot/")
    offenders = [
        str(p.relative_to(ROOT))
        for folder in ("shared", "services")
        for p in (ROOT / folder).rglob("*.py")
        if p.name != "keys.py" and pattern.search(p.read_text())
    ]
    assert offenders == []


@pytest.mark.parametrize("msg", EXAMPLES, ids=lambda e: type(e).__name__)
def test_round_trip(msg):
    back = codec.decode(type(msg), codec.encode(msg))
    if isinstance(msg, m.TutorAck):  # NaN != NaN: compare the rest
        assert math.isnan(back.value) and dataclasses.replace(back, value=0.0) == dataclasses.replace(msg, value=0.0)
    else:
        assert back == msg


def test_every_message_type_has_an_example():
    assert set(TOPICS.values()) <= {type(e) for e in EXAMPLES}


@pytest.mark.parametrize("msg", EXAMPLES, ids=lambda e: type(e).__name__)
def test_truncated_bytes_give_the_typed_error(msg):
    data = codec.encode(msg)
    for cut in range(0, len(data), max(1, len(data) // 25)):
        with pytest.raises(codec.DecodeError):
            codec.decode(type(msg), data[:cut])


@settings(max_examples=300, deadline=None)
@given(data=st.binary(max_size=300), cls=st.sampled_from(list(TOPICS.values())))
def test_random_bytes_give_the_typed_error_or_a_valid_message(data, cls):
    try:
        out = codec.decode(cls, data)
    except codec.DecodeError:
        return
    assert isinstance(out, cls)


REPLACEMENTS = st.sampled_from(
    [0, -1, 1, 7, 2**31, 2**63 - 1, -(2**63), 0.0, 0.5, -0.5, 1.0, 2.0, 1e300, math.nan, math.inf, -math.inf]
    + [True, False, None, "", "wall", "close", "cat", [], [0.5], [0.5] * 25, [1] * 25, [True] * 3, {}, {"a": 1}]
)


@settings(max_examples=600, deadline=None)
@given(data=st.data())
def test_the_fast_path_takes_only_what_the_checker_takes_and_makes_the_same_message(data):
    """``codec._fast`` is a second, generated validator: on any body, one field or item
    replaced at any depth (an int where a float goes, NaN, a wrong length, an unknown
    choice, a nested message broken), it makes exactly the checker's message or leaves the
    body to the checker; and it takes every message as ``encode`` writes it."""
    msg = data.draw(st.sampled_from(EXAMPLES), label="example")
    cls = type(msg)
    body = msgpack.unpackb(codec.encode(msg))
    body.pop("_type")
    assert codec._fast(cls)(dict(body)) is not None, "the fast path refuses what encode writes"
    encoded = codec.encode(msg)  # and decode's two paths make the same message of it
    assert codec.encode(codec.decode(cls, encoded, fast=False)) == codec.encode(codec.decode(cls, encoded)) == encoded
    node, key = body, None
    while True:  # walk down to a field or an item, then replace (or delete) it
        keys = list(node) if isinstance(node, dict) else list(range(len(node)))
        if not keys:
            break
        key = data.draw(st.sampled_from(keys), label="key")
        child = node[key]
        if not isinstance(child, dict | list) or not child or data.draw(st.booleans(), label="stop here"):
            break
        node = child
    if key is not None:
        if isinstance(node, dict) and data.draw(st.booleans(), label="delete"):
            del node[key]
        else:
            node[key] = data.draw(REPLACEMENTS, label="value")
    fast = codec._fast(cls)(msgpack.unpackb(msgpack.packb(body)))
    try:
        checked = codec._checker(cls)(msgpack.unpackb(msgpack.packb(body)))
    except codec._Invalid:
        assert fast is None
        return
    assert fast is None or codec.encode(fast) == codec.encode(checked)


def _mutations(body: dict):
    """Every field replaced by a value of the wrong kind."""
    for key, value in body.items():
        if key == "_type":
            continue
        for bad in ("text", 1.5, None, [1, 2], {"a": 1}, True, float("nan")):
            if type(bad) is type(value) or (isinstance(value, float) and isinstance(bad, float) and bad == bad):
                continue
            yield key, bad


@pytest.mark.parametrize("msg", EXAMPLES, ids=lambda e: type(e).__name__)
def test_wrong_types_give_the_typed_error(msg):
    body = msgpack.unpackb(codec.encode(msg))
    failures = 0
    for key, bad in _mutations(body):
        if isinstance(msg, (m.TutorReward, m.TutorAck)) and key == "value" and isinstance(bad, float):
            continue  # non-finite tutor values are allowed through, for the hub to refuse
        if key in ("split", "requested") and bad is None:
            continue  # an optional field
        with pytest.raises(codec.DecodeError):
            codec.decode(type(msg), msgpack.packb({**body, key: bad}))
        failures += 1
    assert failures > 0


def test_specific_errors_say_what_is_wrong():
    p = msgpack.unpackb(codec.encode(EXAMPLES[1]))
    cases = {
        "expected 25 values, got 24": {**p, "s": p["s"][:-1]},
        "missing field 's'": {k: v for k, v in p.items() if k != "s"},
        "is not finite": {**p, "fiducial_x": float("nan")},
        "unknown field 'bogus'": {**p, "bogus": 1},
        "must lie in [0, 1]": {**p, "s": [2.0] * 25},
        "is not one of": {**p, "collided_with": "cat"},
        "expected a Percept message": {**p, "_type": "Motor"},
    }
    for words, body in cases.items():
        with pytest.raises(codec.DecodeError, match=re.escape(words)):
            codec.decode(m.Percept, msgpack.packb(body))
    with pytest.raises(codec.DecodeError, match="not msgpack"):
        codec.decode(m.Percept, b"\xc1\xc1\xc1")


@pytest.mark.parametrize("msg", EXAMPLES, ids=lambda e: type(e).__name__)
def test_well_formed_absurd_integers_are_refused_message_by_message(msg):
    """Every step, region, bin and dimension has a range (messages.INT_BOUNDS); every other
    integer at least int64's. Just outside the range is refused, its edge accepted."""
    body = msgpack.unpackb(codec.encode(msg))
    cls = type(msg)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    checked = 0
    for key, value in body.items():
        if type(value) is not int or key not in fields:
            continue
        meta = fields[key].metadata
        low, high = m.INT_BOUNDS.get(key, codec.INT64)
        low, high = meta.get("min", low), meta.get("max", high)
        for bad in (low - 1, high + 1, -(2**63) if low > -(2**63) else None, 10**12 if high < 10**12 else None):
            if bad is None or not -(2**63) <= bad < 2**64:  # msgpack cannot carry it at all
                continue
            with pytest.raises(codec.DecodeError, match="outside"):
                codec.decode(cls, msgpack.packb({**body, key: bad}))
        for edge in (low, high):
            if -(2**63) <= edge < 2**63:
                try:
                    codec.decode(cls, msgpack.packb({**body, key: edge}))
                except codec.DecodeError as exc:
                    assert "outside" not in str(exc), exc  # refused for another (cross-field) reason only
        checked += 1
    assert checked > 0 or not any(type(v) is int for v in body.values())


def test_a_split_on_a_dimension_outside_the_layout_and_an_empty_region_table_are_refused():
    learning = next(e for e in EXAMPLES if isinstance(e, m.Learning) and e.split is not None)
    body = msgpack.unpackb(codec.encode(learning))
    with pytest.raises(codec.DecodeError, match="split.dim"):
        codec.decode(m.Learning, msgpack.packb({**body, "split": {**body["split"], "dim": 10**6}}))
    with pytest.raises(codec.DecodeError, match="three different regions"):
        codec.decode(m.Learning, msgpack.packb({**body, "split": {**body["split"], "low": body["split"]["parent"]}}))
    table = next(e for e in EXAMPLES if isinstance(e, m.RegionTable))
    with pytest.raises(codec.DecodeError, match="at least one region"):
        codec.decode(m.RegionTable, msgpack.packb({**msgpack.unpackb(codec.encode(table)), "regions": []}))


def test_a_region_table_with_a_wrong_length_or_negative_count_per_bin_is_refused():
    table = next(e for e in EXAMPLES if isinstance(e, m.RegionTable))
    body = msgpack.unpackb(codec.encode(table))
    region = body["regions"][0]
    for seen, words in (([4], "differ in length"), ([4, -1], "negative count")):
        bad = {**body, "regions": [{**region, "bin_seen": seen}]}
        with pytest.raises(codec.DecodeError, match=words):
            codec.decode(m.RegionTable, msgpack.packb(bad))


@pytest.mark.parametrize(
    "t", [0, 1, 127, 128, 255, 256, 65_535, 65_536, 2**32 - 1, 2**32, 2**62, -1, -32, -33, -(2**63)]
)
def test_the_step_is_read_without_decoding_at_every_width_msgpack_gives_it(t):
    for msg in EXAMPLES:
        data = codec.encode(dataclasses.replace(msg, t=t))
        assert codec.peek_t(data) == t, type(msg).__name__


@settings(max_examples=300, deadline=None)
@given(data=st.binary(max_size=300), cls=st.sampled_from(list(TOPICS.values())))
def test_bytes_whose_step_cannot_be_read_are_no_message(data, cls):
    """The bus drops bytes as they arrive when ``peek_t`` finds no step: none of them may decode."""
    try:
        out = codec.decode(cls, data)
    except codec.DecodeError:
        return
    assert codec.peek_t(data) == out.t
