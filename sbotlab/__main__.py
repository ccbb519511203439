import sys

from sbotlab.cli import main

sys.exit(main())
