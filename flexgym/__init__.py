"""flexgym: flexible-aircraft flight dynamics (Hesse, Murua & Palacios framework)."""

__version__ = "0.1.0"
