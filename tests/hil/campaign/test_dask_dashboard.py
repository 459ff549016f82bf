"""Issue 32 item 8: the Dask dashboard of ``hil campaign --dask`` is not blank: bokeh, which distributed needs
to serve it, is installed with the rig, and a local cluster's dashboard serves its status page."""

from __future__ import annotations

import urllib.request


def test_a_local_clusters_dashboard_serves_its_status_page():
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address="127.0.0.1:0") as cluster:
        port = cluster.scheduler.http_server.port
        assert cluster.dashboard_link.endswith(f":{port}/status")
        url = f"http://127.0.0.1:{port}/status"                  # bound to loopback: the cluster's own
        with urllib.request.urlopen(url, timeout=60) as page:
            body = page.read().decode(errors="replace")
            assert page.status == 200
    assert "bokeh" in body.lower() and "Dask needs bokeh" not in body
