"""The contract's fast constructor: what model_construct makes, from columns."""

from __future__ import annotations

import pytest
from pydantic import BaseModel, ConfigDict, Field

from hephaestos.models import (
    Line,
    LineAttributes,
    LineDrawing,
    collector_paused,
    construct_from_columns,
)


def test_construct_from_columns_equals_model_construct_with_defaults_and_extras():
    columns = {"contrast": [1.5, 2.5], "n_pixels": [10, 12], "neighbours": [[2], [1]], "probability": [0.2, 0.9]}
    made = construct_from_columns(LineAttributes, columns, 2)
    for k, instance in enumerate(made):
        want = LineAttributes.model_construct(**{name: column[k] for name, column in columns.items()})
        assert instance == want
        assert instance.__dict__ == want.__dict__ and list(instance.__dict__) == list(want.__dict__)
        assert instance.model_fields_set == want.model_fields_set == {"contrast", "n_pixels", "neighbours"}
        assert instance.model_extra == want.model_extra == {"probability": columns["probability"][k]}
        assert instance.model_dump() == LineAttributes.model_validate(instance.model_dump()).model_dump()
    # Each instance has its own containers: changing one changes no other.
    made[0].grey_mean = 3.0
    assert made[1].grey_mean is None and "grey_mean" not in made[1].model_fields_set


def test_construct_from_columns_calls_default_factories_for_each_instance():
    lines = construct_from_columns(Line, {"id": [1, 2], "x1": [0.0, 0.0], "y1": [0.0, 0.0], "x2": [1.0, 2.0],
                                          "y2": [0.0, 0.0]}, 2)
    assert lines[0].attributes == LineAttributes() and lines[0].attributes is not lines[1].attributes
    drawing = LineDrawing(width=4, height=4, lines=lines)
    assert LineDrawing.model_validate_json(drawing.model_dump_json()) == drawing
    assert construct_from_columns(LineAttributes, {}, 3) == [LineAttributes()] * 3


def test_construct_from_columns_refuses_short_columns_and_models_it_cannot_build():
    with pytest.raises(ValueError, match="contrast"):
        construct_from_columns(LineAttributes, {"contrast": [1.0]}, 2)

    class Aliased(BaseModel):
        model_config = ConfigDict(populate_by_name=True)
        value: float = Field(0.0, alias="v")

    with pytest.raises(TypeError, match="aliases"):
        construct_from_columns(Aliased, {"value": [1.0]}, 1)


def test_construct_from_columns_gives_every_instance_its_own_dict_fields_set_and_extras():
    # The containers are made from one template each (a dict of the field
    # names, a frozenset of the set fields): none may be shared.
    columns = {"contrast": [1.0, 2.0, 3.0], "probability": [0.1, 0.2, 0.3]}
    made = construct_from_columns(LineAttributes, columns, 3)
    for name in ("__dict__", "__pydantic_fields_set__", "__pydantic_extra__"):
        assert len({id(getattr(instance, name)) for instance in made}) == 3, name
    made[0].contrast = 9.0
    made[0].grey_mean = 4.0
    made[0].probability = 0.5
    made[0].__pydantic_extra__["label"] = "edge"
    assert [a.contrast for a in made] == [9.0, 2.0, 3.0] and made[1].grey_mean is None
    assert made[1].model_fields_set == made[2].model_fields_set == {"contrast"}
    assert made[1].model_extra == {"probability": 0.2} and made[2].model_extra == {"probability": 0.3}
    assert [a.model_dump_json() for a in made[1:]] == [a.model_dump_json() for a in
                                                        (LineAttributes.model_construct(contrast=c, probability=p)
                                                         for c, p in ((2.0, 0.2), (3.0, 0.3)))]
    lines = construct_from_columns(Line, {"id": [1, 2], "x1": [0.0, 0.0], "y1": [0.0, 0.0], "x2": [1.0, 2.0],
                                          "y2": [0.0, 0.0], "attributes": made[1:]}, 2)
    assert [line.__pydantic_extra__ for line in lines] == [None, None]
    lines[0].x1 = 0.5
    lines[0].attributes.steepness = 1.0
    assert lines[1].x1 == 0.0 and lines[1].attributes.steepness is None
    assert lines[1].model_fields_set == {"id", "x1", "y1", "x2", "y2", "attributes"}


def test_construct_from_columns_restores_the_garbage_collector_state():
    import gc

    enabled = gc.isenabled()
    try:
        gc.disable()
        construct_from_columns(LineAttributes, {"contrast": [1.0]}, 1)
        assert not gc.isenabled()
        gc.enable()
        construct_from_columns(LineAttributes, {"contrast": [1.0]}, 1)
        assert gc.isenabled()
    finally:
        (gc.enable if enabled else gc.disable)()


@pytest.fixture
def collector_on():
    """The collector enabled and collected for the test, its state restored after."""
    import gc

    enabled = gc.isenabled()
    frozen = gc.get_freeze_count()
    gc.enable()
    gc.collect()
    yield gc
    if gc.get_freeze_count() != frozen:
        gc.unfreeze()
    (gc.enable if enabled else gc.disable)()


def test_collector_paused_files_what_it_made_in_the_oldest_generation(collector_on):
    # Without the filing, the first young collection after the block walks every
    # new container, and the next middle-generation one again.
    gc = collector_on
    with collector_paused():
        assert not gc.isenabled()
        made = [[k] for k in range(2000)]
    assert gc.isenabled() and gc.get_freeze_count() == 0
    oldest = {id(o) for o in gc.get_objects(generation=2)}
    assert all(id(item) in oldest for item in made)
    # Disabled on entry: left disabled, and nothing is moved.
    gc.disable()
    with collector_paused():
        more = [[k] for k in range(10)]
    assert not gc.isenabled()
    assert not any(id(item) in {id(o) for o in gc.get_objects(generation=2)} for item in more)


def test_collector_paused_files_no_young_garbage_made_before_it_with_the_old_objects(
    collector_on,
):
    # Filing everything young into the oldest generation would leave cycles made
    # before the block to full collections only, which the collector starts by
    # counting what young collections promote: a loop of small cycles and
    # drawings would never collect them.
    import weakref

    class Cycle:
        pass

    cycle = Cycle()
    cycle.self = cycle
    alive = weakref.ref(cycle)
    del cycle
    with collector_paused():
        made = [[k] for k in range(100)]
    assert alive() is None
    assert made[0] == [0]


def test_collector_paused_leaves_a_program_that_freezes_objects_its_frozen_ones(collector_on):
    gc = collector_on
    gc.freeze()
    frozen = gc.get_freeze_count()
    assert frozen > 0
    with collector_paused():
        [[k] for k in range(100)]
    assert gc.get_freeze_count() == frozen and gc.isenabled()
