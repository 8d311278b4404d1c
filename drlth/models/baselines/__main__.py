"""``python -m drlth.models.baselines ARGS``: a thin alias of the ``drlth`` command.

Kept so that older commands keep working; ``drlth.models`` registers the baselines itself, so
``drlth train configs/baselines/mmrl_short.yaml`` and ``drlth eval --checkpoint RUN`` are the
documented commands (docs/BASELINES.md).
"""

import sys

from drlth.cli.main import main

sys.exit(main())
