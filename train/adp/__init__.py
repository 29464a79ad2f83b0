"""PyTorch reference of adpro's noise predictor (issue 4). Mirrors core/predictor in C++."""
