import pytest

from fishmotion import FishmotionError, get_species, species_names


def test_trout_is_table_1():
    s = get_species("rainbow-trout")
    assert (s.length_m, s.wavelength_m, s.wave_speed_mps, s.speed_ratio) == (0.105, 0.09345, 0.378, 0.7)
    assert 0.2 <= s.glide_drag <= 0.3 and 0.8 <= s.brake_drag <= 1.0


def test_three_builds():
    builds = {get_species(n).build: get_species(n) for n in species_names()}
    assert {"streamlined", "blunt", "elongated"} <= set(builds)
    assert 0.7 <= builds["blunt"].glide_drag <= 0.8
    assert builds["elongated"].wavelength_m < builds["elongated"].length_m  # more than one wave on an eel


def test_envelope_shape(species_name):
    a = get_species(species_name).amplitude
    neck = min(range(6), key=lambda i: a[i])
    assert 0 < neck < 6 and a[0] > a[neck] and max(a) == a[-1]


def test_unknown_species():
    with pytest.raises(FishmotionError, match="unknown species 'shark'"):
        get_species("shark")
