"""Scene files cannot break the package: a broken file is skipped with a warning at import, ids are
unique, every value is type-checked, the crowd must start inside walls that enclose it, and a
huge file is refused (docs/scene_files.md)."""
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import sfm_env
from sfm_env.envs import _register_folder, register_scene_file, registered_ids
from sfm_env.scene_files import MAX_FILE_BYTES, load_scene_file

ROOT = Path(__file__).resolve().parents[1]
ROOM = textwrap.dedent("""
    [scene]
    walls = [[[0.0, 0.0], [12.0, 0.0]], [[0.0, 6.0], [12.0, 6.0]], [[0.0, 0.0], [0.0, 6.0]],
             [[8.0, 0.0], [8.0, 2.5]], [[8.0, 3.5], [8.0, 6.0]], [[12.0, 0.0], [12.0, 6.0]]]
    exits = [[[8.0, 0.0], [8.0, 6.0]]]
    route = [[[8.0, 2.84], [8.0, 3.16]], [[12.0, 0.0], [12.0, 6.0]]]
    [scene.crowd]
    n_pedestrians = 20
    x_range = [0.3, 6.0]
    y_range = [0.3, 5.7]
""")


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text)
    return path


def test_the_shipped_scene_files_load():
    for path in sorted((ROOT / "envs").glob("*.toml")):
        assert load_scene_file(path).make_scene(params=sfm_env.SFMParams(), seed=1).n_pedestrians > 0


def test_a_malformed_file_in_the_scene_folder_does_not_break_the_import(tmp_path):
    """One malformed envs/*.toml made `import sfm_env` fail."""
    write(tmp_path, "a_broken.toml", "this is [not toml")
    write(tmp_path, "b_bad_id.toml", "id = 5\n" + ROOM)
    write(tmp_path, "c_good.toml", 'id = "test/FolderRoom-v0"\n' + ROOM)
    with pytest.warns(UserWarning) as caught:
        _register_folder(tmp_path)
    messages = " ".join(str(w.message) for w in caught)
    assert "a_broken.toml" in messages and "b_bad_id.toml" in messages
    assert "test/FolderRoom-v0" in registered_ids()
    env = sfm_env.envs.make("test/FolderRoom-v0")
    assert len(env.possible_agents) == 20


def test_import_survives_a_broken_file_in_the_repository_folder(tmp_path):
    broken = ROOT / "envs" / "zz_test_broken_file.toml"
    broken.write_text("id = ")
    try:
        done = subprocess.run([sys.executable, "-W", "always", "-c", "import sfm_env; print(sfm_env.__version__)"],
                              capture_output=True, text=True, timeout=120)
    finally:
        broken.unlink()
    assert done.returncode == 0, done.stderr
    assert "zz_test_broken_file.toml" in done.stderr


def test_an_id_declared_twice_is_registered_as_an_error_naming_both(tmp_path):
    """A file sorting earlier that declared id = "sfm_env/SmallRoom-v0" silently took the id over."""
    write(tmp_path, "a.toml", 'id = "test/Twice-v0"\n' + ROOM)
    write(tmp_path, "b.toml", 'id = "test/Twice-v0"\n' + ROOM)
    with pytest.warns(UserWarning, match="declared by 2 scene files"):
        _register_folder(tmp_path)
    with pytest.raises(sfm_env.InvalidParameter, match="a.toml.*b.toml"):
        sfm_env.envs.make("test/Twice-v0")


def test_a_taken_id_is_refused(tmp_path):
    taker = write(tmp_path, "taker.toml", 'id = "sfm_env/SmallRoom-v0"\n' + ROOM)
    with pytest.raises(sfm_env.InvalidParameter, match="already registered"):
        register_scene_file(taker)
    builtin = write(tmp_path, "builtin.toml", 'id = "sfm_env/Bottleneck-v0"\n' + ROOM)
    with pytest.raises(sfm_env.InvalidParameter, match="already registered"):
        register_scene_file(builtin)
    assert "sfm_env/SmallRoom-v0" in registered_ids()


@pytest.mark.parametrize("text, match", [
    ("id = 5\n" + ROOM, "id must be a string"),
    ('description = 3\n' + ROOM, "description"),
    ("[params]\nk_n = 'soft'\n" + ROOM, "k_n"),
    ("params = 5\n" + ROOM, r"\[params\] must be a table"),
    ("[env]\nmax_cycles = 'x'\n" + ROOM, "max_cycles"),
    ("[env]\nfoo = 1\n" + ROOM, "unknown key"),
    (ROOM.replace("n_pedestrians = 20", "n_pedestrians = 'x'"), "n_pedestrians"),
    (ROOM.replace("x_range = [0.3, 6.0]", "x_range = 'x'"), "x_range"),
    (ROOM.replace("x_range = [0.3, 6.0]", "x_range = ['a', 'b']"), "x_range"),
    (ROOM.replace("exits = [[[8.0, 0.0], [8.0, 6.0]]]", "exits = 7"), "exits"),
    (ROOM.replace("route = [[[8.0, 2.84], [8.0, 3.16]], [[12.0, 0.0], [12.0, 6.0]]]", "route = 'door'"), "route"),
    # a stage mixing a point with a number (found by the scene-file fuzz test: was a TypeError)
    (ROOM.replace("route = [[[8.0, 2.84], [8.0, 3.16]], [[12.0, 0.0], [12.0, 6.0]]]", "route = [[[], 0]]"),
     r"route\[0\] must be a point .* mixed with numbers"),
    (ROOM.replace("route = [[[8.0, 2.84], [8.0, 3.16]], [[12.0, 0.0], [12.0, 6.0]]]", "route = [[12.0, [0.0, 6.0]]]"),
     r"route\[0\]"),
    ("[scene]\nbuiltin = 5\n", "builtin"),
    ("[scene]\nbuiltin = 'bottleneck'\ndoor_width = 'wide'\n", "door_width"),
    ("[scene]\nbuiltin = 'bottleneck'\nflavour = 1\n", "flavour"),
    # 2**64 pedestrians (found by the scene-file fuzz test: numpy's sqrt of an int beyond int64, a TypeError)
    ("[scene]\nbuiltin = 'bottleneck'\nn_pedestrians = 1.8446744073709552e+19\n", r"n_pedestrians must be an integer in \[1, 10000000\]"),
    ("[scene]\nbuiltin = 'wuppertal_bottleneck'\nn_pedestrians = 1.8446744073709552e+19\n", "n_pedestrians"),
])
def test_values_of_the_wrong_type_are_named(tmp_path, text, match):
    """Scene-file values of the wrong type gave KeyError and TypeError."""
    with pytest.raises(sfm_env.SFMError, match=match):
        load_scene_file(write(tmp_path, "room.toml", text))


def test_a_crowd_outside_the_walls_is_refused(tmp_path):
    text = ROOM.replace("x_range = [0.3, 6.0]", "x_range = [13.0, 18.0]")
    with pytest.raises(sfm_env.InvalidParameter, match="do not enclose the crowd"):
        load_scene_file(write(tmp_path, "outside.toml", text))


def test_open_walls_are_refused(tmp_path):
    text = ROOM.replace(", [[12.0, 0.0], [12.0, 6.0]]]", "]")  # no far wall: the outside is open
    with pytest.raises(sfm_env.InvalidParameter, match="walk off to infinity"):
        load_scene_file(write(tmp_path, "open.toml", text))
    # ... unless the evacuees are removed beyond the exit
    removed = text.replace("route =", "removal_distance = 2.0\nroute =")
    assert load_scene_file(write(tmp_path, "removed.toml", removed)).make_scene(
        params=sfm_env.SFMParams(), seed=0).n_pedestrians == 20


def test_a_huge_file_is_refused_without_reading_it_all(tmp_path):
    """Reading /dev/zero as a scene file ran to MemoryError."""
    with pytest.raises(sfm_env.InvalidParameter, match="larger than"):
        load_scene_file("/dev/zero")
    big = write(tmp_path, "big.toml", "# " + "x" * MAX_FILE_BYTES)
    with pytest.raises(sfm_env.InvalidParameter, match="larger than"):
        load_scene_file(big)


def test_a_custom_room_has_bounds_its_walls_enclose(tmp_path):
    scene = load_scene_file(write(tmp_path, "room.toml", ROOM)).make_scene(params=sfm_env.SFMParams(), seed=0)
    assert scene.bounds == ((0.0, 12.0), (0.0, 6.0))


@pytest.mark.parametrize("key", ["seed = 5", "params = 1"])
def test_a_builtin_scene_with_seed_or_params_names_where_they_belong(tmp_path, key):
    """`builtin = "bottleneck"` plus `seed = 5` or `params = 1` was a TypeError "SceneSpec.build() got
    multiple values"."""
    path = write(tmp_path, "builtin.toml", f"[scene]\nbuiltin = 'bottleneck'\nn_pedestrians = 4\n{key}\n")
    with pytest.raises(sfm_env.UnknownOption, match=rf"\[scene\] {key.split()[0]} = .* is not a scene option.*\[params\]"):
        load_scene_file(path)


@pytest.mark.parametrize("path", [None, 5, ["envs/small_room.toml"]])
def test_a_path_that_is_not_a_path_is_an_invalid_type(path):
    with pytest.raises(sfm_env.errors.InvalidType, match="a scene file must be given as a path"):
        load_scene_file(path)
