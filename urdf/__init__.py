"""Robot descriptions shipped with nonholo (installed as the package data ``nonholo.urdf``)."""
