"""Contracts and plumbing shared by every curiobot service: keys, messages, codec, bus, config."""
