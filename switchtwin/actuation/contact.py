"""Contact laws, now defined in :mod:`switchtwin.parts` (re-exported here)."""

from switchtwin.parts.deck import DeckSupport
from switchtwin.parts.hopper import HopperLink
from switchtwin.parts.paper_contact import PaperLaw
from switchtwin.parts.pin_in_slot import PinInSlot

__all__ = ["DeckSupport", "HopperLink", "PaperLaw", "PinInSlot"]
