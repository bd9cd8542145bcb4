import sys

from quadhil.cli import main

sys.exit(main())
