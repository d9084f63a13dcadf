"""Tools built on the kernel: the speed-against-error sweep."""
