from http import HTTPStatus
from typing import Any
from urllib.parse import quote

import httpx

from ... import errors
from ...client import AuthenticatedClient, Client
from ...models.error_body import ErrorBody
from ...models.failure_replay import FailureReplay
from ...types import Response


def _get_kwargs(
    id: int,
) -> dict[str, Any]:

    _kwargs: dict[str, Any] = {
        "method": "post",
        "url": "/api/v1/failures/{id}/replay".format(
            id=quote(str(id), safe=""),
        ),
    }

    return _kwargs


def _parse_response(
    *, client: AuthenticatedClient | Client, response: httpx.Response
) -> ErrorBody | FailureReplay | None:
    if response.status_code == 200:
        response_200 = FailureReplay.from_dict(response.json())

        return response_200

    if response.status_code == 202:
        response_202 = FailureReplay.from_dict(response.json())

        return response_202

    if response.status_code == 400:
        response_400 = ErrorBody.from_dict(response.json())

        return response_400

    if response.status_code == 401:
        response_401 = ErrorBody.from_dict(response.json())

        return response_401

    if response.status_code == 404:
        response_404 = ErrorBody.from_dict(response.json())

        return response_404

    if response.status_code == 408:
        response_408 = ErrorBody.from_dict(response.json())

        return response_408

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
) -> Response[ErrorBody | FailureReplay]:
    return Response(
        status_code=HTTPStatus(response.status_code),
        content=response.content,
        headers=response.headers,
        parsed=_parse_response(client=client, response=response),
    )


def sync_detailed(
    id: int,
    *,
    client: AuthenticatedClient,
) -> Response[ErrorBody | FailureReplay]:
    """Make a failure replayable: 200 when its trajectory is there (kept by the run with
    `keep_failed`, or simulated again before); otherwise 202 with the `replay_failure` job that
    simulates it again from its seed and scenario (an A_EP attempt from the run's source demo and
    configuration, a rollout with the iteration's policies): the same episode the run simulated.

    Args:
        id (int):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorBody | FailureReplay]
    """

    kwargs = _get_kwargs(
        id=id,
    )

    response = client.get_httpx_client().request(
        **kwargs,
    )

    return _build_response(client=client, response=response)


def sync(
    id: int,
    *,
    client: AuthenticatedClient,
) -> ErrorBody | FailureReplay | None:
    """Make a failure replayable: 200 when its trajectory is there (kept by the run with
    `keep_failed`, or simulated again before); otherwise 202 with the `replay_failure` job that
    simulates it again from its seed and scenario (an A_EP attempt from the run's source demo and
    configuration, a rollout with the iteration's policies): the same episode the run simulated.

    Args:
        id (int):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorBody | FailureReplay
    """

    return sync_detailed(
        id=id,
        client=client,
    ).parsed


async def asyncio_detailed(
    id: int,
    *,
    client: AuthenticatedClient,
) -> Response[ErrorBody | FailureReplay]:
    """Make a failure replayable: 200 when its trajectory is there (kept by the run with
    `keep_failed`, or simulated again before); otherwise 202 with the `replay_failure` job that
    simulates it again from its seed and scenario (an A_EP attempt from the run's source demo and
    configuration, a rollout with the iteration's policies): the same episode the run simulated.

    Args:
        id (int):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        Response[ErrorBody | FailureReplay]
    """

    kwargs = _get_kwargs(
        id=id,
    )

    response = await client.get_async_httpx_client().request(**kwargs)

    return _build_response(client=client, response=response)


async def asyncio(
    id: int,
    *,
    client: AuthenticatedClient,
) -> ErrorBody | FailureReplay | None:
    """Make a failure replayable: 200 when its trajectory is there (kept by the run with
    `keep_failed`, or simulated again before); otherwise 202 with the `replay_failure` job that
    simulates it again from its seed and scenario (an A_EP attempt from the run's source demo and
    configuration, a rollout with the iteration's policies): the same episode the run simulated.

    Args:
        id (int):

    Raises:
        errors.UnexpectedStatus: If the server returns an undocumented status code and Client.raise_on_unexpected_status is True.
        httpx.TimeoutException: If the request takes longer than Client.timeout.

    Returns:
        ErrorBody | FailureReplay
    """

    return (
        await asyncio_detailed(
            id=id,
            client=client,
        )
    ).parsed
