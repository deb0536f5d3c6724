"""The base layer of papf: what every other package may import, importing none of them
(nor numba): input validation, stage registries, angles, the range/bearing geometry and
the stage contracts."""
