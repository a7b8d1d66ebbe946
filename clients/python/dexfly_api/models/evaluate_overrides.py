from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Self, TypeVar, cast

from attrs import define as _attrs_define

from ..types import UNSET, Unset

T = TypeVar("T", bound="EvaluateOverrides")


@_attrs_define
class EvaluateOverrides:
    """Overrides of an evaluate job (`dexfly eval`): a finished flywheel or baseline job's policies
    on a set again.

        Attributes:
            run_job (int): The flywheel or baseline job whose run directory holds the policies.
            iteration (int | None | Unset): Whose policies (default: the set's iteration for o:N, the last for oep).
            runs (int | None | Unset): Independent runs (default 5, at most 20).
            set_ (None | str | Unset): `oep` (default, the final T_OEP), `oep_dev` (the development T_OEP) or `o:N`.
    """

    run_job: int
    iteration: int | None | Unset = UNSET
    runs: int | None | Unset = UNSET
    set_: None | str | Unset = UNSET

    def to_dict(self) -> dict[str, Any]:
        run_job = self.run_job

        iteration: int | None | Unset
        if isinstance(self.iteration, Unset):
            iteration = UNSET
        else:
            iteration = self.iteration

        runs: int | None | Unset
        if isinstance(self.runs, Unset):
            runs = UNSET
        else:
            runs = self.runs

        set_: None | str | Unset
        if isinstance(self.set_, Unset):
            set_ = UNSET
        else:
            set_ = self.set_

        field_dict: dict[str, Any] = {}

        field_dict.update(
            {
                "run_job": run_job,
            }
        )
        if iteration is not UNSET:
            field_dict["iteration"] = iteration
        if runs is not UNSET:
            field_dict["runs"] = runs
        if set_ is not UNSET:
            field_dict["set"] = set_

        return field_dict

    @classmethod
    def from_dict(cls, src_dict: Mapping[str, Any]) -> Self:
        d = dict(src_dict)
        run_job = d.pop("run_job")

        def _parse_iteration(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        iteration = _parse_iteration(d.pop("iteration", UNSET))

        def _parse_runs(data: object) -> int | None | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(int | None | Unset, data)

        runs = _parse_runs(d.pop("runs", UNSET))

        def _parse_set_(data: object) -> None | str | Unset:
            if data is None:
                return data
            if isinstance(data, Unset):
                return data
            return cast(None | str | Unset, data)

        set_ = _parse_set_(d.pop("set", UNSET))

        evaluate_overrides = cls(
            run_job=run_job,
            iteration=iteration,
            runs=runs,
            set_=set_,
        )

        return evaluate_overrides
