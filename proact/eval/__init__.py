"""proact.eval"""
