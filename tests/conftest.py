import pytest

from fishmotion import SpeciesTable, get_species, species_names


@pytest.fixture(params=species_names())
def species_name(request):
    return request.param


@pytest.fixture
def trout():
    return get_species("rainbow-trout")


@pytest.fixture
def trout_table(trout):
    return SpeciesTable.of((trout,))

