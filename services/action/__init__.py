"""Action selection: eq. 3 of the paper, exploration and the safety filter."""
