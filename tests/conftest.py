"""The suite's flights start no background compile (`cosim.precompile`): its own test turns it on."""

import os

from cosim.precompile import ENV

os.environ[ENV] = "0"
