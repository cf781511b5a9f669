#!/usr/bin/env bash
# in_host.sh NAME CMD...: run CMD on the host of graph process NAME, i.e. exec it inside that host's network
# namespace with the namespaces' DDS environment (discovery on the hosts' subnet, UDP only). scripts/run_hosts.sh
# sets GESTURE_HRI_HOST_MAP ("NAME=NETNS ...", from gesture_hri.netns.NODE_HOSTS) and GESTURE_HRI_HOST_ENV.
# A process no host is planned for is refused (exit 2): nothing runs in the machine's own namespace.
set -euo pipefail
name="${1:?in_host.sh NAME CMD...}"; shift
for entry in ${GESTURE_HRI_HOST_MAP:-}; do
  if [ "${entry%%=*}" = "$name" ]; then
    # shellcheck disable=SC2086  # GESTURE_HRI_HOST_ENV is a list of NAME=VALUE words
    exec ip netns exec "${entry#*=}" env ${GESTURE_HRI_HOST_ENV:-} "$@"
  fi
done
echo "in_host: no host for process '$name' (gesture_hri.netns.NODE_HOSTS)" >&2
exit 2
