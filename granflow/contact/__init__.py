"""Contact detection: the neighbour search, contact batches for law kernels, the
per-contact history of particle pairs and wall contacts, periodic images and the threads
the pair kernels run on."""
