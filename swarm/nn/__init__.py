"""Neural building blocks: the GCN spatial block and the GRU temporal block."""
