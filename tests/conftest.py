import torch

# One thread: the networks are tiny, and a second spinning thread on a shared 2-core machine slows
# everything down many times over.
torch.set_num_threads(1)
