"""proact.bench"""
