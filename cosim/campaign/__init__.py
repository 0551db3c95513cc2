"""Monte Carlo campaigns: a TOML file of dispersions flown as many cases, on local processes or a Dask cluster.

Floors, each importing only those above it: `dispersions` (how one input varies), `schema` (the campaign
file), `cases` (cases and their flight settings), `work` (flying a chunk of them: the worker side), `store`
(the output folder, written as chunks arrive), `executors` (local pool, Dask), `runner` (chunks over an
executor), `report` and `plots` (what a user reads), `refly` (one flight again, for `cosim fly --from-case`).
"""
