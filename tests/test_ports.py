"""Choosing ports for listeners started later (``curiobot.commands.ports``)."""

from __future__ import annotations

import socket

from curiobot.commands import ports


def test_free_ports_lie_below_the_ephemeral_range_are_distinct_and_can_be_listened_on():
    low = ports._ephemeral_low()
    chosen = [ports.free_port() for _ in range(8)]
    assert len(set(chosen)) == len(chosen)  # several chosen before any binds: no two alike
    assert all(low - ports.LISTEN_SPAN <= p < low for p in chosen)  # never a source port of a connection
    with socket.socket() as s:
        s.bind(("127.0.0.1", chosen[0]))
        s.listen()
        assert not ports.port_free(chosen[0])
        assert ports.free_port() != chosen[0]  # one that is taken is passed over


def test_a_port_an_outgoing_connection_holds_is_never_chosen():
    """The bench's peer ring failed with "address in use" when a port bind(0) had given was
    meanwhile the source port of another relay's connection: such ports are never chosen."""
    with socket.socket() as server:
        server.bind(("127.0.0.1", ports.free_port()))
        server.listen()
        with socket.create_connection(server.getsockname()) as client:
            source = client.getsockname()[1]
            assert source >= ports._ephemeral_low()
            assert source not in {ports.free_port() for _ in range(64)}
