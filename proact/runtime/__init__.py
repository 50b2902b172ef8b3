"""proact.runtime"""
