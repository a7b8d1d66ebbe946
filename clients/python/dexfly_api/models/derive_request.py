from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Self, TypeVar, cast

from attrs import define as _attrs_define

from ..models.derive_op import DeriveOp
from ..types import UNSET, Unset

if TYPE_CHECKING:
    from ..models.selection import Selection


T = TypeVar("T", bound="DeriveRequest")


@_attrs_define
class DeriveRequest:
    """A derived dataset request (`POST /datasets`). Fields another operation uses are refused.

    Attributes:
        op (DeriveOp): What to make of the parents.
        parents (list[int]): The datasets to derive from: one, or for `merge` two to 16.
        per_scenario (int | None | Unset): `sample`: trajectories kept per scenario (≥ 1).
        seed (int | None | Unset): `split`, `sample`: the seed that orders scenarios or trajectories (default 0).
        select (None | Selection | Unset):
        validation (float | None | Unset): `split`: the share of scenarios in the validation dataset, 0 < v < 1 (default
            0.2;
            at least one scenario on each side).
    """

    op: DeriveOp
    parents: list[int]
    per_scenario: int | None | Unset = UNSET
    seed: int | None | Unset = UNSET
    select: None | Selection | Unset = UNSET
    validation: float | None | Unset = UNSET

    def to_dict(self) -> dict[str, Any]:
        from ..models.selection import Selection

        op = self.op.value

        parents = self.parents

        per_scenario: int | None | Unset
        if isinstance(self.per_scenario, Unset):
            per_scenario = UNSET
        else:
            per_scenario = self.per_scenario

        seed: int | None | Unset
        if isinstance(self.seed, Unset):
            seed = UNSET
        else:
            seed = self.seed

        select: dict[str, Any] | None | Unset
        if isinstance(self.select, Unset):
            select = UNSET
        elif isinstance(self.select, Selection):
            select = self.select.to_dict()
        else:
            select = self.select

        validation: float | None | Unset
        if isinstance(self.validation, Unset):
            validation = UNSET
        else:
            validation = self.validation

        field_dict: dict[str, Any] = {}

        field_dict.update(
            {
                "op": op,
                "parents": parents,
            }
        )
        if per_scenario is not UNSET:
            field_dict["per_scenario"] = per_scenario
        if seed is not UNSET:
            field_dict["seed"] = seed
        if select is not UNSET:
            field_dict["select"] = select
        if validation is not UNSET:
            field_dict["validation"] = validation

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        from ..models.selection import Selection

        d = dict(src_dict)
        op = DeriveOp(d.pop("op"))

        parents = cast(list[int], d.pop("parents"))

        def _parse_per_scenario(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        per_scenario = _parse_per_scenario(d.pop("per_scenario", UNSET))

        def _parse_seed(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        seed = _parse_seed(d.pop("seed", UNSET))

        def _parse_select(data: object) -> None | Selection | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            try:
                if not isinstance(data, dict):
                    raise TypeError()
                select_type_0 = Selection.from_dict(data)

                return select_type_0
            except (TypeError, ValueError, AttributeError, KeyError):
                pass
            return cast(None | Selection | Unset, data)

        select = _parse_select(d.pop("select", UNSET))

        def _parse_validation(data: object) -> float | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(float | None | Unset, data)

        validation = _parse_validation(d.pop("validation", UNSET))

        derive_request = cls(
            op=op,
            parents=parents,
            per_scenario=per_scenario,
            seed=seed,
            select=select,
            validation=validation,
        )

        return derive_request
