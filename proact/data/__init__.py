"""proact.data"""
