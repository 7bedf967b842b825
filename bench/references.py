"""Reference engines built from our definitions: scikit-fuzzy (from the package) and pyfuzzylite
(GPL-3.0; bench and tests only, never imported by the packages)."""
from uav_fuzzy_nav.fuzzy.reference import skfuzzy_simulation  # noqa: F401


def fuzzylite_engine(defn):
    import fuzzylite as fl

    from uav_fuzzy_nav.fuzzy.fll import to_fll
    return fl.FllImporter().from_string(to_fll(defn))
