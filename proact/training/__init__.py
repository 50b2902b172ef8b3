"""proact.training"""
