"""The certified engine: interval enclosures, verification at a design, pavings."""
