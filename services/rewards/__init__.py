"""The reward hub: extrinsic and tutor rewards per region (eq. 1-2 of the paper)."""
