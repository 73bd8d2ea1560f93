import sys

from femnet.cli import main

sys.exit(main())
