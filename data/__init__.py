"""Bundled data of excavator-sizing, installed as the package ``excavator_sizing.data``.

designs/     the reference design (the thesis machine), written by ``excavator-size init``
catalogues/  cylinder bores and valve ports (``sizing.bore_catalogue``, ``sizing.port_catalogue``)
scenarios/   simulation scenarios (``excavator-size simulate``, ``init --scenario``)
soils.csv    representative soils for ``soil.name`` (cohesion, density, friction angles, source)

Read these files through ``excavator_sizing.resources.data_path``, never by a path relative to the code.
"""
