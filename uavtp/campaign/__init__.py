"""Campaigns (``uavtp campaign FILE --out DIR``): a grid of cells, scenario x algorithm x
seed x wind, each running the stages of ``uavtp plan / check / fly / replay`` in order,
serially here or as Dask tasks on a LocalCluster or an existing cluster; every finished cell
stored at once in DIR, so a rerun runs only what is missing (docs/formats.md §1, §2).

Modules: :mod:`.spec` reads the campaign file, :mod:`.grid` lays out the cells,
:mod:`.stages` runs one cell, :mod:`.store` keeps the cells and the table, :mod:`.engine`
runs them (serial or Dask), :mod:`.summary` sums them up and draws the figure.
"""
