"""The armctl node for the dora dataflow next to it (armctl.remote.dora_node, docs/remote.md)."""

import sys

from armctl.remote.dora_node import main

sys.exit(main())
