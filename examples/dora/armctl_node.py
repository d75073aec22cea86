"""The armctl node for the dora dataflow next to it (see armctl.dora.node and docs/remote.md)."""

import sys

from armctl.dora.node import main

sys.exit(main())
