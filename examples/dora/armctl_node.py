"""The armctl node for the dora dataflow next to it (armctl.dora.node, docs/remote.md)."""

import sys

from armctl.dora.node import main

sys.exit(main())
