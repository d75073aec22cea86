"""An armctl node for dora-rs dataflows (the ``[dora]`` extra; dora-rs needs Python >= 3.11).

See :mod:`armctl.dora.node` and docs/remote.md; an example dataflow with a leader and a
follower is in examples/dora/.
"""
