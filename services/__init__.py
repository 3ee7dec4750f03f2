"""The curiobot services: each a pure core plus a thin node that binds it to a Bus."""
