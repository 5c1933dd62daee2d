"""Edges that talk to the world: reading scenarios, writing plans. The core never imports these."""
