"""``python -m drlth.models.baselines ARGS``: the ``drlth`` command with the baselines registered.

Until ``drlth.models`` imports :mod:`drlth.models.baselines` itself, ``drlth train`` cannot
build ``mmrl`` / ``alvo`` models; this entry point imports the package first and then runs the
ordinary command line, e.g.
``python -m drlth.models.baselines train configs/baselines/mmrl_town02.yaml``.
"""

import sys

import drlth.models.baselines  # noqa: F401  (registers mmrl, alvo, rgl)
from drlth.cli.main import main

sys.exit(main())
