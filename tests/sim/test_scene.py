"""Scene files: the class tables match the real ones, the grammar is well formed, errors name
the file."""

from __future__ import annotations

import pytest

from wbtm.sim.scene import SceneError, load_scene

KITCHEN = {1: "fetch-from-fridge", 2: "put-back-to-fridge", 3: "prepare-food", 5: "microwaving",
           7: "fetch-from-oven", 8: "pouring", 9: "drinking", 10: "leave-kitchen",
           11: "fill-kettle", 14: "plug-in-kettle", 16: "move-kettle"}
OFFICE = {1: "reading", 2: "walking", 10: "leave-office", 18: "fetch-book", 19: "put-back-book",
          20: "put-down-item", 23: "take-item", 38: "play-computer", 42: "turn-on-monitor",
          43: "turn-off-monitor"}


@pytest.mark.parametrize("name,table,n_forget", [("office", OFFICE, 3), ("kitchen", KITCHEN, 5)])
def test_class_table_is_the_real_one(name, table, n_forget):
    sc = load_scene(name)
    names = sc.class_names()
    assert len(names) == max(table)
    for i, n in enumerate(names, start=1):
        assert n == table.get(i, ""), (i, n)
    assert len(sc.grammar.forgettable) == n_forget
    assert {a.id: a.name for a in sc.actions} == table


def test_fixed_orders_include_monitor_and_book():
    orders = load_scene("office").grammar.fixed_orders()
    assert ("turn-on-monitor", "turn-off-monitor") in orders
    assert ("fetch-book", "put-back-book") in orders
    assert ("turn-off-monitor", "turn-on-monitor") not in orders


def test_mirrored_scene_flips_x():
    sc = load_scene("kitchen")
    m = sc.mirrored()
    assert m.places["fridge"].stand == (-sc.places["fridge"].stand[0], sc.places["fridge"].stand[1])
    assert m.room["x"] == [-sc.room["x"][1], -sc.room["x"][0]]
    assert m.object("microwave").screen == sc.object("microwave").screen  # face -z unchanged


def test_screen_keys_survive_yaml_booleans():
    scr = load_scene("office").object("monitor").screen
    assert scr["start"] == "off" and "on" in scr and "off" in scr


def test_bad_scene_names_file_and_entry(tmp_path):
    text = (load_scene("office").source and open(load_scene("office").source).read())
    bad = tmp_path / "broken.yaml"
    bad.write_text(text.replace("name: fetch-book\n    object: book",
                                "name: fetch-book\n    object: spoon"))
    with pytest.raises(SceneError, match=r"broken\.yaml.*fetch-book.*spoon"):
        load_scene(bad)
    with pytest.raises(SceneError, match="not found"):
        load_scene(tmp_path / "missing.yaml")
