import sys

from impedance_pbd.cli import main

sys.exit(main())
