"""The simulated Pioneer P2-DX in a Stage-like two-room world (DESIGN §4)."""
