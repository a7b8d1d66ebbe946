from http import HTTPStatus
from typing import Any

import httpx

from ... import errors
from ...client import AuthenticatedClient, Client
from ...models.dataset_summary import DatasetSummary
from ...models.derive_request import DeriveRequest
from ...models.error_body import ErrorBody
from ...types import Response


def _get_kwargs(
    *,
    body: DeriveRequest,
) -> dict[str, Any]:
    headers: dict[str, Any] = {}

    _kwargs: dict[str, Any] = {
        "method": "post",
        "url": "/api/v1/datasets",
    }

    _kwargs["json"] = body.to_dict()

    headers["Content-Type"] = "application/json"

    _kwargs["headers"] = headers
    return _kwargs


def _parse_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> ErrorBody | list[DatasetSummary] | None:
    if response.status_code == 201:
        response_201 = []
        _response_201 = response.json()
        for response_201_item_data in _response_201:
            response_201_item = DatasetSummary.from_dict(response_201_item_data)

            response_201.append(response_201_item)

        return response_201

    if response.status_code == 400:
        response_400 = ErrorBody.from_dict(response.json())

        return response_400

    if response.status_code == 401:
        response_401 = ErrorBody.from_dict(response.json())

        return response_401

    if response.status_code == 408:
        response_408 = ErrorBody.from_dict(response.json())

        return response_408

    if response.status_code == 413:
        response_413 = ErrorBody.from_dict(response.json())

        return response_413

    if response.status_code == 415:
        response_415 = ErrorBody.from_dict(response.json())

        return response_415

    if response.status_code == 422:
        response_422 = ErrorBody.from_dict(response.json())

        return response_422

    if response.status_code == 429:
        response_429 = ErrorBody.from_dict(response.json())

        return response_429

    if response.status_code == 500:
        response_500 = ErrorBody.from_dict(response.json())

        return response_500

    if client.raise_on_unexpected_status:
        raise errors.UnexpectedStatus(response.status_code, response.content)
    else:
        return None


def _build_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> Response[ErrorBody | list[DatasetSummary]]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    *,
    client: AuthenticatedClient,
    body: DeriveRequest,
) -> Response[ErrorBody | list[DatasetSummary]]:
    """Derive datasets from stored ones: `filter` (one parent's trajectories matching `select`),
    `merge` (two or more parents of one task), `split` (one parent's scenarios into a train and a
    validation dataset, none in both) or `sample` (at most `per_scenario` trajectories of each
    scenario). Nothing is copied on disk: a derived dataset's trajectories are its parents'
    files. It has its own counts, scenarios, lineage (`lineage.parents`, the parent's
    `lineage.children`), archive and exports. Answers the new datasets (a split: train, then
    validation).

    Args:
        body (DeriveRequest): A derived dataset request (`POST /datasets`). Fields another
            operation uses are refused.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorBody | list[DatasetSummary]]
    """

    kwargs = _get_kwargs(
        body=body,
    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)


def sync(
    *,
    client: AuthenticatedClient,
    body: DeriveRequest,
) -> ErrorBody | list[DatasetSummary] | None:
    """Derive datasets from stored ones: `filter` (one parent's trajectories matching `select`),
    `merge` (two or more parents of one task), `split` (one parent's scenarios into a train and a
    validation dataset, none in both) or `sample` (at most `per_scenario` trajectories of each
    scenario). Nothing is copied on disk: a derived dataset's trajectories are its parents'
    files. It has its own counts, scenarios, lineage (`lineage.parents`, the parent's
    `lineage.children`), archive and exports. Answers the new datasets (a split: train, then
    validation).

    Args:
        body (DeriveRequest): A derived dataset request (`POST /datasets`). Fields another
            operation uses are refused.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorBody | list[DatasetSummary]
    """

    return sync_detailed(
        client=client,
        body=body,
    ).parsed


async def asyncio_detailed(
    *,
    client: AuthenticatedClient,
    body: DeriveRequest,
) -> Response[ErrorBody | list[DatasetSummary]]:
    """Derive datasets from stored ones: `filter` (one parent's trajectories matching `select`),
    `merge` (two or more parents of one task), `split` (one parent's scenarios into a train and a
    validation dataset, none in both) or `sample` (at most `per_scenario` trajectories of each
    scenario). Nothing is copied on disk: a derived dataset's trajectories are its parents'
    files. It has its own counts, scenarios, lineage (`lineage.parents`, the parent's
    `lineage.children`), archive and exports. Answers the new datasets (a split: train, then
    validation).

    Args:
        body (DeriveRequest): A derived dataset request (`POST /datasets`). Fields another
            operation uses are refused.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorBody | list[DatasetSummary]]
    """

    kwargs = _get_kwargs(
        body=body,
    )

    response = await client.get_async_httpx_client().request(**kwargs)

    return _build_response(client=client, response=response)


async def asyncio(
    *,
    client: AuthenticatedClient,
    body: DeriveRequest,
) -> ErrorBody | list[DatasetSummary] | None:
    """Derive datasets from stored ones: `filter` (one parent's trajectories matching `select`),
    `merge` (two or more parents of one task), `split` (one parent's scenarios into a train and a
    validation dataset, none in both) or `sample` (at most `per_scenario` trajectories of each
    scenario). Nothing is copied on disk: a derived dataset's trajectories are its parents'
    files. It has its own counts, scenarios, lineage (`lineage.parents`, the parent's
    `lineage.children`), archive and exports. Answers the new datasets (a split: train, then
    validation).

    Args:
        body (DeriveRequest): A derived dataset request (`POST /datasets`). Fields another
            operation uses are refused.

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorBody | list[DatasetSummary]
    """

    return (
        await asyncio_detailed(
            client=client,
            body=body,
        )
    ).parsed
