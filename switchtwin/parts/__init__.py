"""The switch's physical parts, each law written once (compiled, with its derivatives).

- :mod:`~switchtwin.parts.drive`: DC motor, compliant gearhead and cam inertia;
- :mod:`~switchtwin.parts.cam`: cam profiles (the pin's kinematics);
- contact laws of a cam pin on a rail node: :mod:`~switchtwin.parts.hopper_walls`
  (default: the hopper's floor and slot walls, forces from a potential),
  :mod:`~switchtwin.parts.pin_in_slot` (the earlier law),
  :mod:`~switchtwin.parts.paper_contact` (the paper's literal law);
- :mod:`~switchtwin.parts.deck` (unilateral support) and
  :mod:`~switchtwin.parts.hopper` (the link between two rails' nodes);
- :mod:`~switchtwin.parts.smooth`: the smooth one-sided functions they share.

The controllers' laws live in :mod:`switchtwin.control`.  Each part module holds
its parameters (a frozen dataclass, SI) and its equations as compiled scalar
functions that return their partial derivatives with their values, so both
integration paths and every Jacobian come from the one definition.  How a part
is attached to a switch (which rail nodes and drives it touches) is data: see
:mod:`switchtwin.assembly` and ``docs/adding-a-part.md``.
"""
